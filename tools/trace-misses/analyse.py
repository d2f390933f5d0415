#!/usr/bin/env python3
"""Explains the long runs of the control loop thread in an ftrace record.

usage: tools/trace-misses/analyse.py DIR   (DIR holds trace.txt and the
/proc/stat snapshots written by tools/trace-misses/run.sh)

A run is the loop thread's time on a CPU from being switched in to being
switched out. The loop sleeps between cycles, so a run longer than one period
(1 ms) is a cycle that could not finish in time. For each such run this
prints what else the guest kernel recorded on that CPU meanwhile (interrupts,
IPIs, faults, other tasks) and the longest stretch with no event at all:
time the guest did not account to anything.
"""
import collections, pathlib, re, sys

LOOP = "strata-rt-"
PERIOD = 1e-3
LINE = re.compile(r"^\s*(.+?)-(\d+)\s+\[(\d+)\]\s+\S+\s+([\d.]+):\s+(\w+):\s*(.*)$")


def steal(path):
    out = {}
    for line in path.read_text().splitlines():
        f = line.split()
        out[f[0]] = int(f[8])
    return out


def main(d):
    d = pathlib.Path(d)
    per_cpu = collections.defaultdict(list)
    for line in open(d / "trace.txt", errors="replace"):
        m = LINE.match(line)
        if m:
            comm, pid, cpu, t, event, rest = m.groups()
            per_cpu[int(cpu)].append((float(t), event, rest, comm))
    runs, longest = [], []
    for cpu, events in per_cpu.items():
        start = None
        for i, (t, event, rest, _) in enumerate(events):
            if event != "sched_switch":
                continue
            if f"next_comm={LOOP}" in rest:
                start = (t, i)
            elif f"prev_comm={LOOP}" in rest and start:
                t0, i0 = start
                start = None
                state = re.search(r"prev_state=(\S+)", rest).group(1)
                runs.append((t - t0, cpu, t0, t, i0, i, state))
        if events:
            print(f"cpu{cpu}: {len(events)} events over {events[-1][0] - events[0][0]:.1f} s")
    runs.sort(reverse=True)
    print(f"loop runs: {len(runs)}; longest {runs[0][0] * 1e3:.3f} ms" if runs else "no loop runs found")
    preempted = [r for r in runs if r[6].startswith("R")]
    print(f"runs ended by preemption (not by the loop's sleep): {len(preempted)}")
    long = [r for r in runs if r[0] > PERIOD]
    print(f"runs longer than {PERIOD * 1e3:.0f} ms: {len(long)}")
    for dur, cpu, t0, t1, i0, i1, state in long:
        inside = per_cpu[cpu][i0 : i1 + 1]
        kinds = collections.Counter(e for _, e, _, _ in inside[1:-1])
        gaps = [(b[0] - a[0], a) for a, b in zip(inside, inside[1:])]
        gap, before = max(gaps)
        others = {c for _, e, _, c in inside[1:-1] if not c.startswith(LOOP)}
        ran = sum(
            int(m.group(1))
            for _, e, rest, _ in inside[1:]
            if e == "sched_stat_runtime" and f"comm={LOOP}" in rest
            for m in [re.search(r"runtime=(\d+)", rest)]
            if m
        ) / 1e9
        kinds.pop("sched_stat_runtime", None)
        print(
            f"  cpu{cpu} {t0:.6f}-{t1:.6f}: {dur * 1e3:.3f} ms, left as {state}; "
            f"events inside: {dict(kinds) or 'none'}; other tasks: {sorted(others) or 'none'}; "
            f"longest silent stretch {gap * 1e3:.3f} ms after {before[1]} at {before[0]:.6f}; "
            f"run time the kernel accounted to the loop {ran * 1e3:.3f} ms, "
            f"so {(dur - ran) * 1e3:.3f} ms stolen by the hypervisor"
        )
    b, a = d / "proc-stat-before.txt", d / "proc-stat-after.txt"
    if b.exists() and a.exists():
        sb, sa = steal(b), steal(a)
        print("steal time during the run (USER_HZ ticks of 10 ms): "
              + ", ".join(f"{k} {sa[k] - sb[k]}" for k in sa if k in sb))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "target/trace-misses")
