#!/usr/bin/env python3
"""Runs `strata controller --backend external` against examples/mujoco_driver.py
and prints the run's figures as one JSON line (tests/mujoco.rs reads it).

    check.py --strata target/release/strata --case stand --seconds 30
    check.py --strata target/release/strata --case reach
    check.py --strata target/release/strata --case push
    check.py --strata target/release/strata --case stand --estimate-base

`--estimate-base`: the controller estimates the base (`strata controller
--estimate-base`) from the driver's hardware-shaped states (`mujoco_driver.py
--hardware-like`: joints, the base IMU, the soles' wrenches in their own
axes), and the estimate (`estimate` of `strata/<robot>/telemetry`, about ten
a second of wall time) is compared with MuJoCo's base at the same stamp (the
driver's `--truth` file): `estimation` in the figures, over the samples
under control (orientation error RMS and max in degrees, height error max,
horizontal position error max and last, base linear velocity error RMS and
max, in the base frame; each sample in the logs' `estimation.json`). For
`reach`, the hand's error is also measured in MuJoCo
(`reach_true_max_error`: MuJoCo's `r_wrist` against the target, which the
controller set in its estimated world).

Cases: `stand` (the `stand` behaviour, standing still), `reach` (the `reach`
behaviour and the three targets of examples/teleop.py, each held `--hold`
seconds of robot time; the hand's error at the end of each), `push` (`stand`,
the push scenario's push: 13 % of the weight, world +x, on the torso link
WAIST_R_S at its origin, 0.1 s, 0.5 s after the controller takes over; the CoM's offset
3.4 s after the push). Everything on 127.0.0.1: the controller listens on a
free loopback port, the driver and this script connect to it. Readiness from
the controller's liveliness token, never from sleeps; every wait has a
timeout. Time is the robot's (the state stamps), not the wall clock's.
"""

import argparse
import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import zenoh

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
# examples/teleop.py's offsets from the hand's start.
REACH_OFFSETS = [(0.10, 0.0, 0.05), (0.05, -0.08, 0.12), (0.12, 0.04, -0.02)]
# push.rs: PUSH_FRACTION of m g for PUSH_DURATION, recovery checked 3.4 s later.
PUSH_FRACTION, PUSH_DURATION, PUSH_AT, RECOVERY = 0.13, 0.1, 0.5, 3.4
MASS = 62.4


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def session(endpoint):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    return zenoh.open(conf)


def wait(what, predicate, timeout):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise SystemExit(f"check: timed out waiting for {what}")
        time.sleep(0.01)


class Truth:
    """MuJoCo's state at each stamp the driver published (`--truth`)."""

    def __init__(self, table):
        self.rows = {row[0]: row for row in table["rows"]}

    def at(self, stamp):
        # The stamps are the same floats on both sides (JSON round-trips
        # them exactly); a nearest match within a microsecond otherwise.
        row = self.rows.get(stamp)
        if row is None:
            near = min(self.rows, key=lambda t: abs(t - stamp))
            row = self.rows[near] if abs(near - stamp) < 1e-6 else None
        return row


def quat_angle(a, b):
    """The angle (rad) between two unit quaternions (x y z w)."""
    dot = abs(sum(x * y for x, y in zip(a, b)))
    return 2.0 * math.acos(min(1.0, dot))


def estimation_errors(estimates, truth, start, push_at, save=None):
    """The estimate against MuJoCo's base, over the samples from `start`
    (robot time: the first command); the window of a second from the push
    separately."""
    rows = []
    for e in estimates:
        if e["stamp"] < start - 1e-9:
            continue
        row = truth.at(e["stamp"])
        if row is None:
            continue
        p, quat, v = e["base_pose"][:3], e["base_pose"][3:7], e["base_twist"][:3]
        rows.append({
            "t": e["stamp"] - start,
            "orientation": math.degrees(quat_angle(quat, row[4:8])),
            "height": p[2] - row[3],
            "horizontal": math.hypot(p[0] - row[1], p[1] - row[2]),
            "velocity": math.dist(v, row[8:11]),
            "velocity_std": e.get("linear_velocity_std"),
            "gyro_bias": e.get("gyro_bias"),
            "tilt_residual": e.get("tilt_residual"),
        })
    if save:
        with open(save, "w") as f:
            json.dump(rows, f)

    def summary(rs):
        if not rs:
            return {"samples": 0}
        rms = lambda k: math.sqrt(sum(r[k] ** 2 for r in rs) / len(rs))
        return {
            "samples": len(rs),
            "orientation_rms_deg": rms("orientation"),
            "orientation_max_deg": max(r["orientation"] for r in rs),
            "height_max_abs_m": max(abs(r["height"]) for r in rs),
            "height_last_m": rs[-1]["height"],
            "horizontal_max_m": max(r["horizontal"] for r in rs),
            "horizontal_last_m": rs[-1]["horizontal"],
            "velocity_rms_m_s": rms("velocity"),
            "velocity_max_m_s": max(r["velocity"] for r in rs),
        }

    out = {"estimates_received": len(estimates), **summary(rows)}
    if push_at is not None:
        out["push_window"] = summary([r for r in rows if push_at <= r["t"] < push_at + 1.0])
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strata", required=True, help="the strata executable")
    parser.add_argument("--case", choices=["stand", "reach", "push"], required=True)
    parser.add_argument("--seconds", type=float, default=None, help="robot time under control")
    parser.add_argument("--hold", type=float, default=2.0, help="robot seconds per reach target")
    parser.add_argument("--pace", choices=["realtime", "lockstep"], default="lockstep")
    parser.add_argument("--model", choices=["faithful", "naive"], default="faithful")
    parser.add_argument("--timeout", type=float, default=600.0, help="wall seconds for the whole run")
    parser.add_argument("--push-scale", type=float, default=1.0, help="the push times this (margin probes)")
    parser.add_argument("--driver-arg", action="append", default=[], help="passed on to the driver")
    parser.add_argument("--estimate-base", action="store_true",
                        help="hardware-shaped states, the base estimated by the controller, compared with MuJoCo's")
    parser.add_argument("--settle", type=float, default=0.0,
                        help="robot seconds the driver holds the robot still before it applies the controller's "
                             "torques (the estimator converging first); the figures count from the end of it")
    args = parser.parse_args()

    behaviour = "reach" if args.case == "reach" else "stand"
    seconds = args.seconds
    if seconds is None:
        seconds = {"stand": 30.0, "reach": 1.0 + len(REACH_OFFSETS) * args.hold + 0.5,
                   "push": PUSH_AT + PUSH_DURATION + RECOVERY}[args.case]
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    robot = "jvrc1"
    logs = tempfile.mkdtemp(prefix="strata-mujoco-")
    controller_log = open(os.path.join(logs, "controller.log"), "w")
    controller = subprocess.Popen(
        [args.strata, "controller", "--robot", robot, "--robots", os.path.join(REPO, "robots"),
         "--backend", "external", "--behaviour", behaviour, "--zenoh-listen", endpoint,
         *(["--estimate-base"] if args.estimate_base else [])],
        stdout=controller_log, stderr=subprocess.STDOUT,
    )
    driver = None
    result = {"case": args.case, "pace": args.pace, "model": args.model, "seconds": seconds, "logs": logs,
              "estimate_base": args.estimate_base, "settle": args.settle}
    truth_file = os.path.join(logs, "truth.json")
    try:
        with session(endpoint) as s:
            alive = threading.Event()
            s.liveliness().declare_subscriber(f"strata/{robot}/alive", lambda _: alive.set(), history=True)
            deadline = time.monotonic() + 120
            while not alive.wait(0.1):
                if controller.poll() is not None:
                    raise SystemExit(f"check: the controller exited ({controller.returncode}); see {logs}")
                if time.monotonic() > deadline:
                    raise SystemExit("check: timed out waiting for the controller's alive token")
            hand = {}
            events = []
            s.declare_subscriber(f"strata/{robot}/primitives/right_hand/state",
                                 lambda smp: hand.update(json.loads(smp.payload.to_bytes())))
            s.declare_subscriber(f"strata/{robot}/events",
                                 lambda smp: events.append(json.loads(smp.payload.to_bytes())))
            estimates = []

            telemetry = {}

            def on_telemetry(smp):
                t = json.loads(smp.payload.to_bytes())
                telemetry.update(t)
                e = t.get("estimate")
                if e is not None:
                    estimates.append(e)

            s.declare_subscriber(f"strata/{robot}/telemetry", on_telemetry)
            report = os.path.join(logs, "driver.json")
            cmd = [sys.executable, os.path.join(REPO, "examples", "mujoco_driver.py"), "--robot", robot,
                   "--connect", endpoint, "--pace", args.pace, "--model", args.model,
                   "--seconds", str(seconds), "--report", report, "--first-command-timeout", "60",
                   *args.driver_arg]
            if args.estimate_base:
                cmd += ["--hardware-like", "--truth", truth_file]
            if args.settle:
                cmd += ["--hold-for", str(args.settle)]
            if args.case == "push":
                cmd += ["--push", f"{PUSH_AT}:{args.push_scale * PUSH_FRACTION * MASS * 9.81}:{PUSH_DURATION}:WAIST_R_S"]
            driver_log = open(os.path.join(logs, "driver.log"), "w")
            driver = subprocess.Popen(cmd, stdout=driver_log, stderr=subprocess.STDOUT)
            if args.case == "reach":
                wait("the right hand's state", lambda: "position" in hand or driver.poll() is not None, 120)
                goal = s.declare_publisher(f"strata/{robot}/primitives/right_hand/goal")
                # Settle 1 s of robot time under control first.
                t0 = hand.get("stamp", 0.0)
                wait("1 s of robot time", lambda: hand["stamp"] >= t0 + args.settle + 1.0 or driver.poll() is not None,
                     args.timeout)
                start = list(hand["position"][:3])
                errors = []
                for dx, dy, dz in REACH_OFFSETS:
                    target = [start[0] + dx, start[1] + dy, start[2] + dz]
                    goal.put(json.dumps({"position": target}))
                    t = hand["stamp"]
                    wait("a reach target's hold", lambda: hand["stamp"] >= t + args.hold or driver.poll() is not None,
                         args.timeout)
                    p = hand["position"][:3]
                    errors.append({"target": target, "error": math.dist(p, target), "feasible": hand.get("feasible"),
                                   "stamp": hand["stamp"]})
                result["reach"] = errors
                result["reach_max_error"] = max(e["error"] for e in errors)
            deadline = time.monotonic() + args.timeout
            while driver.poll() is None:
                if time.monotonic() > deadline:
                    raise SystemExit(f"check: the driver did not finish within {args.timeout} s; see {logs}")
                time.sleep(0.05)
            with open(report) as f:
                result["driver"] = json.load(f)
            result["events"] = [e for e in events if e.get("type") != "telemetry"][:20]
            # The controller's cycle cost (estimator included with --estimate-base).
            result["compute"] = {k: telemetry.get(k) for k in
                                 ("cycles", "compute_median_ns", "compute_p99_ns", "compute_max_ns", "deadline_misses")}
            if args.estimate_base:
                with open(truth_file) as f:
                    truth = Truth(json.load(f))
                start = result["driver"].get("first_command_time") or 0.0
                result["estimation"] = estimation_errors(estimates, truth, start, result["driver"].get("push_at"),
                                                         os.path.join(logs, "estimation.json"))
                if args.case == "reach":
                    for e in result["reach"]:
                        row = truth.at(e["stamp"])
                        e["true_error"] = math.dist(row[14:17], e["target"]) if row else None
                    result["reach_true_max_error"] = max(e["true_error"] for e in result["reach"])
    finally:
        for p in (driver, controller):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
    print(json.dumps(result))


if __name__ == "__main__":
    main()
