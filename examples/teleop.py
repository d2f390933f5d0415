#!/usr/bin/env python3
"""Move JVRC-1's right hand over Zenoh from Python and print its feasibility.

Needs the `eclipse-zenoh` package from PyPI (`pip install eclipse-zenoh`) and
a running Strata system with the `reach` behaviour active:

    cargo run --release -- up                 # terminal 1 (prints the token)
    curl -X PUT -H "Authorization: Bearer $TOKEN" \
         -d '{"name":"reach"}' -H 'content-type: application/json' \
         http://127.0.0.1:8080/v1/robots/jvrc1/behaviour
    python3 examples/teleop.py                # terminal 2

It reads the hand's current position from its state publication, sends
three targets in turn on `strata/jvrc1/primitives/right_hand/goal` (the
payload `{"position": [x, y, z]}` of strata-schemas' GoalMsg), and prints
the hand's error, feasibility flag and margin, and every event.
"""

import argparse
import json
import math
import threading
import time

import zenoh


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="jvrc1")
    parser.add_argument("--primitive", default="right_hand")
    parser.add_argument("--connect", default="tcp/127.0.0.1:7447")
    parser.add_argument("--hold", type=float, default=2.0, help="seconds per target")
    args = parser.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))

    base = f"strata/{args.robot}"
    state_key = f"{base}/primitives/{args.primitive}/state"
    latest = {}
    have_state = threading.Event()

    def on_state(sample: "zenoh.Sample") -> None:
        latest.update(json.loads(sample.payload.to_bytes()))
        have_state.set()

    def on_event(sample: "zenoh.Sample") -> None:
        print("event:", sample.payload.to_bytes().decode())

    with zenoh.open(conf) as session:
        session.declare_subscriber(state_key, on_state)
        session.declare_subscriber(f"{base}/events", on_event)
        goal = session.declare_publisher(f"{base}/primitives/{args.primitive}/goal")
        if not have_state.wait(10.0):
            raise SystemExit(f"no state on {state_key}: is `strata up` running with `reach` active?")
        x, y, z = latest["position"][:3]
        for dx, dy, dz in [(0.10, 0.0, 0.05), (0.05, -0.08, 0.12), (0.12, 0.04, -0.02)]:
            target = [x + dx, y + dy, z + dz]
            goal.put(json.dumps({"position": target}))
            time.sleep(args.hold)
            p = latest["position"]
            error = math.dist(p[:3], target)
            print(
                f"target {[round(t, 3) for t in target]}: error {error * 1000:.1f} mm, "
                f"feasible {latest['feasible']}, margin {latest['margin']:.3f}"
            )


if __name__ == "__main__":
    main()
