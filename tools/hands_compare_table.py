#!/usr/bin/env python3
"""Markdown table comparing hand-model candidates on held-out `gpos eval hands` JSONs.

Usage: tools/hands_compare_table.py DIR TAG [TAG...]
reads DIR/eval_TAG_SET.json (true-box crops) and DIR/eval_TAG_det_SET.json (detector-placed,
`--crop-errors`) for the five held-out sets of models/hands.md."""
import json, sys
run_dir, tags = sys.argv[1], sys.argv[2:]
sets = ["hands_held_almost", "hands_held_normal", "hands_held_dim", "hands_held_dark", "hands_held_gloves"]
print("| set | crops | model | pck_0_1 | pa_mpjpe_mm | gesture_auc | gesture_tp | gesture_tn | almost_ok called OK |")
print("|---|---|---|---|---|---|---|---|---|")
for det in ("", "det_"):
    for s in sets:
        for t in tags:
            d = json.load(open(f"{run_dir}/eval_{t}_{det}{s}.json"))
            ao = d["ok_rate_by_gesture"].get("almost_ok", {})
            print(f"| {s}{' (detector-placed)' if det else ''} | {d['n_crops']} | {t} | {d['pck_0_1']:.3f} | {d['pa_mpjpe_mm']:.1f} | "
                  f"{d['gesture_auc']:.3f} | {d['gesture_tp']:.3f} | {d['gesture_tn']:.3f} | {ao.get('ok_rate', float('nan')):.3f} ({ao.get('n', 0)}) |")
