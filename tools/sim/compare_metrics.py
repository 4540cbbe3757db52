#!/usr/bin/env python3
"""Two metrics.json of the same run (a named scenario and its shipped file) agree in every
simulated number (timing fields excepted)."""
import json
import math
import sys

SKIP = {"sim_speed_x_realtime", "scenario_file"}
a, b = (json.load(open(p)) for p in sys.argv[1:3])
bad = []
for k, va in a.items():
    if k in SKIP:
        continue
    vb = b.get(k)
    if isinstance(va, float) or isinstance(vb, float):
        if va is None or vb is None or not math.isclose(va, vb, rel_tol=1e-6, abs_tol=1e-9):
            bad.append((k, va, vb))
    elif va != vb:
        bad.append((k, va, vb))
if bad:
    for k, va, vb in bad:
        print("differs: %s: %r vs %r" % (k, va, vb))
    sys.exit(1)
print("compare_metrics: %d fields equal" % len(a))
