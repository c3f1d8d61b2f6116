#!/usr/bin/env python3
"""Write the 84 paired negative runs as a bench JSON for tools/rerun_bench_runs.py: the two_ok,
almost_ok and coil_adjust runs of session 16's seven mixed batches (`gpos bench scenarios
--positive 0 --negative 28 --stop-probes 0 --seed S` for S = 113, 141, ..., 281), on which every
workflow, crop and model change since session 17 was compared run by run. Run i of a batch plays
the i-th negative scenario in catalog order (ok_short, patient_ok, coil_adjust, two_ok, almost_ok,
photo_ok, idle) on seed S + 100000 + i, as `gpos bench scenarios` plans it. "motions" is what the
shipped pipeline did before session 19's dual crops (almost_ok 100243 moved), so that the rerun's
"new motions" are measured against it.

  tools/paired_negatives.py --out runs/paired84.json
  tools/rerun_bench_runs.py --gpos build/bin/gpos --out runs/neg84 runs/paired84.json
"""
import argparse, json, sys

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("--out", required=True, help="the JSON file to write")
a = ap.parse_args()
NEGATIVE = ["ok_short", "patient_ok", "coil_adjust", "two_ok", "almost_ok", "photo_ok", "idle"]
runs = []
for batch in range(113, 282, 28):
    for i in range(28):
        scenario, seed = NEGATIVE[i % len(NEGATIVE)], batch + 100000 + i
        if scenario in ("two_ok", "almost_ok", "coil_adjust"):
            runs.append({"kind": "negative", "scenario": scenario, "seed": seed,
                         "source": "sim:%s?seed=%d" % (scenario, seed), "motions": 1 if seed == 100243 else 0})
try:
    with open(a.out, "w") as f:
        json.dump({"runs": runs}, f, indent=1)
except OSError as e:
    sys.exit("--out %s: cannot write (%s)" % (a.out, e.strerror))
print("wrote %s: %d runs" % (a.out, len(runs)))
