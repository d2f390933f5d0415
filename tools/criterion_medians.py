#!/usr/bin/env python3
"""Print the median of every criterion benchmark under target/criterion.

usage: tools/criterion_medians.py [GROUP_PREFIX]   (run from the repository root)
"""
import json, pathlib, sys

root = pathlib.Path("target/criterion")
prefix = sys.argv[1] if len(sys.argv) > 1 else ""
for est in sorted(root.glob("**/new/estimates.json")):
    name = "/".join(est.parts[2:-2])
    if not name.startswith(prefix):
        continue
    e = json.loads(est.read_text())
    m = e["median"]["point_estimate"]
    lo, hi = e["median"]["confidence_interval"]["lower_bound"], e["median"]["confidence_interval"]["upper_bound"]
    unit, div = ("us", 1e3) if m >= 1e3 else ("ns", 1.0)
    print(f"{name:45s} median {m/div:10.3f} {unit}   [{lo/div:.3f}, {hi/div:.3f}]")
