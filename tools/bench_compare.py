#!/usr/bin/env python3
"""Side-by-side Table 1 figures of `gpos eval benchmark` JSON files (one row per file):
  tools/bench_compare.py runs/det_v3/bench_val.json runs/det_v4/bench_val.json"""
import json, sys

if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
    print(__doc__)
    sys.exit(0 if len(sys.argv) > 1 else 2)
KEYS = ["det_rate", "tp_rate", "tn_rate", "auc", "rmse_px", "n_okay_localized", "target_error_median_mm",
        "target_error_p95_mm"]
runs = []  # every file is read and checked before anything is printed
for p in sys.argv[1:]:
    try:
        d = json.load(open(p))
    except (OSError, ValueError) as e:
        sys.exit("bench_compare: %s: %s" % (p, e))
    missing = [k for k in KEYS if not isinstance(d, dict) or k not in d]
    if missing:
        sys.exit("bench_compare: %s: not a `gpos eval benchmark` JSON (missing %s)" % (p, ", ".join(missing)))
    runs.append((p, d))
print("| file | Det | TP | TN | AUC | RMSE px (n) | target median / p95 mm | okay lost: patient's / score / not detected |")
print("|---|---|---|---|---|---|---|---|")
for p, d in runs:
    m = d.get("misses", {})
    print("| %s | %.1f %% | %.1f %% | %.1f %% | %.3f | %.1f (%d) | %.1f / %.0f | %d / %d / %d |" % (
        p, 100 * d["det_rate"], 100 * d["tp_rate"], 100 * d["tn_rate"], d["auc"], d["rmse_px"],
        d["n_okay_localized"], d["target_error_median_mm"], d["target_error_p95_mm"],
        m.get("marked_patient", 0), m.get("gesture", 0), m.get("not_detected", 0)))
