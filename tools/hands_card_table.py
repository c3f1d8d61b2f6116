#!/usr/bin/env python3
"""Prints the held-out table of models/hands.md from `gpos eval hands --json` files.

  tools/hands_card_table.py runs/hands/eval_held_{normal,dim,dark,gloves}.json
"""
import json, sys

keys = ["pck_0_05", "pck_0_1", "pck_0_2", "epe_px", "mpjpe_mm", "pa_mpjpe_mm", "gesture_auc", "gesture_tp",
        "gesture_tn", "hagrid18_f1"]

def fmt(k, v):
    if v is None:
        return "–"
    return f"{v:.1f}" if k.endswith("_px") or k.endswith("_mm") else f"{v:.3f}"

print("| held-out set | " + " | ".join(keys) + " | crops (OK / not) |")
print("|---" * (len(keys) + 2) + "|")
for p in sys.argv[1:]:
    j = json.load(open(p))
    name = j["data"].rstrip("/").split("/")[-1]
    print(f"| {name} | " + " | ".join(fmt(k, j.get(k)) for k in keys) +
          f" | {j['n_crops']} ({j['n_ok']} / {j['n_not_ok']}) |")
