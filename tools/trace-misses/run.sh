#!/bin/sh
# Runs the service loop benchmark under ftrace and explains each long cycle.
#
# usage: tools/trace-misses/run.sh [SECONDS]   (from the repository root; root
# and tracefs needed). Builds the bench first, then records scheduler, IRQ,
# IPI, NMI and page-fault events on every CPU for the whole run, and prints
# for every run of the loop thread longer than one period (1 ms) what the
# guest kernel did on that CPU meanwhile (tools/trace-misses/analyse.py).
set -eu
seconds=${1:-60}
T=/sys/kernel/tracing
[ -d "$T/events" ] || mount -t tracefs nodev "$T"
cargo bench -p strata-controller --bench loop --no-run
out=${TRACE_OUT:-target/trace-misses}
mkdir -p "$out"
events="sched/sched_switch sched/sched_stat_runtime sched/sched_wakeup sched/sched_migrate_task irq irq_vectors ipi nmi exceptions"
echo 0 > "$T/tracing_on"
echo > "$T/trace"
echo 200000 > "$T/buffer_size_kb"
echo mono > "$T/trace_clock"
for e in $events; do
    [ -e "$T/events/$e/enable" ] && echo 1 > "$T/events/$e/enable"
done
grep "^cpu" /proc/stat > "$out/proc-stat-before.txt"
echo 1 > "$T/tracing_on"
cargo bench -p strata-controller --bench loop -- "$seconds" | tee "$out/bench.txt"
echo 0 > "$T/tracing_on"
for e in $events; do
    [ -e "$T/events/$e/enable" ] && echo 0 > "$T/events/$e/enable"
done
for c in "$T"/per_cpu/cpu*; do
    echo "$(basename "$c"): $(grep -E '^overrun' "$c/stats") (events lost when not 0)"
done
cat "$T/trace" > "$out/trace.txt"
echo > "$T/trace"
echo 1408 > "$T/buffer_size_kb"
grep "^cpu" /proc/stat > "$out/proc-stat-after.txt"
python3 "$(dirname "$0")/analyse.py" "$out"
