#!/usr/bin/env python3
"""Why the technician's OK hand is marked as the patient's on a benchmark (docs/pipeline.md).

  gpos eval benchmark --data data/bench_held_dim_random --results runs/res_dim.jsonl
  tools/patient_miss_analysis.py data/bench_held_dim_random runs/res_dim.jsonl

For each okay frame whose detected hand at the truth ring centre is marked patient: was the
technician's body detected, did the association vector's end land in the patient's box, the bed
box, or nowhere, and how far (in body-box sizes) from each body centre it ended."""
import json, sys

def inside(b, p, m=0.0):
    return b[0] - m <= p[0] <= b[2] + m and b[1] - m <= p[1] <= b[3] + m

def iou(a, b):
    x0, y0, x1, y1 = max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3])
    i = max(0, x1 - x0) * max(0, y1 - y0)
    u = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - i
    return i / u if u > 0 else 0

def box(b):
    return [b["x0"], b["y0"], b["x1"], b["y1"]] if isinstance(b, dict) else b

def hand_at(res, c):
    """The detected hand whose box holds the truth ring centre (3 px margin), best score first, as
    `gpos eval benchmark` finds it for `misses`."""
    at = None
    for h in res["hands"]:
        if inside(box(h["box"]), c, 3.0) and (at is None or h["score"] > at["score"]):
            at = h
    return at

labels = [json.loads(l) for l in open(sys.argv[1] + "/labels.jsonl")]
results = [json.loads(l) for l in open(sys.argv[2])]
n_ok = n_pat = 0
rows = []
for lab, res in zip(labels, results):
    if lab["label"] != "okay" or lab["center_px"] is None:
        continue
    n_ok += 1
    c = lab["center_px"]
    at = hand_at(res, c)
    if at is None or not at["patient"]:
        continue
    n_pat += 1
    t = lab["truth"]
    tech_bodies = [b for b in t["bodies"] if b["role"] != "patient"]
    pat_bodies = [b for b in t["bodies"] if b["role"] == "patient"]
    dets = [d for d in res["bodies_and_bed"] if d["category"] == "body"]
    beds = [d for d in res["bodies_and_bed"] if d["category"] == "bed"]
    # The true owner: the truth hand at the centre.
    owner = None
    for th in t["hands"]:
        if th.get("is_ok") and th["role"] != "patient" and inside(th["box"], c, 3.0):
            owner = t["bodies"][th["body"]]
    owner_found = owner is not None and any(iou(box(d["box"]), owner["box"]) >= 0.5 for d in dets)
    hb = box(at["box"])
    hc = [(hb[0] + hb[2]) / 2, (hb[1] + hb[3]) / 2]
    end = [hc[0] + at["assoc_px"][0], hc[1] + at["assoc_px"][1]]
    where = "none"
    for d in dets:
        if inside(box(d["box"]), end):
            where = "patient-body" if any(iou(box(d["box"]), p["box"]) >= 0.5 for p in pat_bodies) else "other-body"
            break
    in_bed = any(inside(box(b["box"]), end) for b in beds)
    owner_rule = owner["rule_patient"] if owner else None
    rows.append((owner_found, where, in_bed, owner_rule, at["body_index"]))

print(f"okay frames {n_ok}, truth hand marked patient {n_pat}")
from collections import Counter
print("technician body detected:", Counter(r[0] for r in rows))
print("assoc end lands in:", Counter(r[1] for r in rows))
print("assoc end in bed box:", Counter(r[2] for r in rows))
print("owner's TRUE box is over 0.65 in the bed (the rule refuses even truth):", Counter(r[3] for r in rows))
print("(body found, end lands, in bed):", Counter((r[0], r[1], r[2]) for r in rows).most_common())

# The association vector itself on those hands: predicted against the truth's.
import math
def pairs():
    for lab, res in zip(labels, results):
        if lab["label"] != "okay" or lab["center_px"] is None:
            continue
        c = lab["center_px"]
        at = hand_at(res, c)
        th = next((th for th in lab["truth"]["hands"] if th.get("is_ok") and th["role"] != "patient"
                   and inside(th["box"], c, 3.0)), None)
        if at is None or th is None:
            continue
        yield at, th, lab["truth"]
ratios, angs, ratios_p = [], [], []
for at, th, t in pairs():
    p, g = at["assoc_px"], th["assoc_px"]
    lp, lg = math.hypot(*p), math.hypot(*g)
    if lg < 1:
        continue
    a = abs((math.degrees(math.atan2(p[1], p[0]) - math.atan2(g[1], g[0])) + 180) % 360 - 180)
    (ratios_p if at["patient"] else ratios).append(lp / lg)
    angs.append(a)
def q(v, f):
    v = sorted(v); return v[int(f * (len(v) - 1))] if v else float("nan")
print(f"technician OK hands: |pred assoc| / |true| median {q(ratios + ratios_p, .5):.2f} "
      f"(marked patient {q(ratios_p, .5):.2f} of {len(ratios_p)}, kept {q(ratios, .5):.2f} of {len(ratios)}); "
      f"direction error median {q(angs, .5):.0f} deg, p90 {q(angs, .9):.0f}")
