#!/usr/bin/env python3
"""Prints the held-out table of models/detector.md from `gpos eval detector --json` files.

  tools/detector_card_table.py runs/det/eval_held_{normal,dim,dark,gloves}.json
"""
import json, sys

keys = ["hand_map50", "hand_map50_95", "det_rate", "angle_mae_deg", "angle_p95_deg", "assoc_acc",
        "patient_filter_acc"]
print("| held-out set | " + " | ".join(keys) + " | GT hands (ignored) |")
print("|---" * (len(keys) + 2) + "|")
for p in sys.argv[1:]:
    j = json.load(open(p))
    name = j["data"].rstrip("/").split("/")[-1]
    c = j["counts"]
    print(f"| {name} | " + " | ".join(f"{j[k]:.3f}" if "deg" not in k else f"{j[k]:.1f}" for k in keys) +
          f" | {c['gt_hands']} ({c.get('ignored_hands', 0)}) |")
