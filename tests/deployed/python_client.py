"""A Python client of a Strata deployment (issue 13, item 2: any Zenoh 1.10
client opens the role files): the observer's file reads the controller's
telemetry through the router, the operator's file puts a head goal until the
telemetry counts it applied. Prints one JSON line of what it saw; exits 1 if
the goal was not applied within the deadline.

python python_client.py OBSERVER.json5 OPERATOR.json5 ROBOT
"""

import json
import sys
import time

import zenoh

DEADLINE_S = 10.0


def next_telemetry(telemetry, deadline):
    """The next telemetry message, or None once the deadline has passed."""
    while time.monotonic() < deadline:
        sample = telemetry.try_recv()
        if sample is not None:
            return json.loads(sample.payload.to_bytes())
        time.sleep(0.01)
    return None


def main():
    observer_file, operator_file, robot = sys.argv[1:4]
    goal_key = f"strata/{robot}/primitives/head/goal"
    goal = json.dumps({"orientation": [0.0, 0.0, 0.0, 1.0]})
    deadline = time.monotonic() + DEADLINE_S
    observer = zenoh.open(zenoh.Config.from_file(observer_file))
    operator = zenoh.open(zenoh.Config.from_file(operator_file))
    try:
        telemetry = observer.declare_subscriber(
            f"strata/{robot}/telemetry", zenoh.handlers.RingChannel(4)
        )
        first = next_telemetry(telemetry, deadline)
        if first is None:
            print(json.dumps({"error": "no telemetry through the router"}))
            return 1
        seen = first
        while seen is not None and seen["goals_applied"] <= first["goals_applied"]:
            operator.put(goal_key, goal)
            seen = next_telemetry(telemetry, deadline)
        applied = None if seen is None else seen["goals_applied"]
        print(json.dumps({"first_goals_applied": first["goals_applied"], "goals_applied": applied}))
        return 0 if applied is not None else 1
    finally:
        operator.close()
        observer.close()


if __name__ == "__main__":
    sys.exit(main())
