#!/usr/bin/env python3
"""Where the pipeline loses its okay frames: per okay frame of a benchmark, what happened to the
technician's OK hand (gpos eval benchmark --results FILE on a twin benchmark folder).

  build/bin/gpos eval benchmark --data data/bench_val --json runs/bv.json --results runs/bv.jsonl
  tools/ok_losses.py runs/bv.jsonl data/bench_val/labels.jsonl [--threshold 0.75]

Buckets (the OK hand = the truth's technician hand with is_ok; matched to the detection of highest
IoU): not detected (IoU < 0.3), called the patient's (then: attached to a wrong body, the right body
called the patient, no body), not estimated, score below the threshold, found. Then the image-level
TP / TN at a few thresholds for the OK head, the HaGRID head's "ok" class and their mean.
tools/patient_miss_analysis.py digs further into the "called the patient's" bucket. Standard library only.
"""
import argparse
import json
from collections import Counter


def iou(a, b):
    x1, y1, x2, y2 = max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3])
    i = max(0.0, x2 - x1) * max(0.0, y2 - y1)
    u = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - i
    return i / u if u > 0 else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results")
    ap.add_argument("labels")
    ap.add_argument("--threshold", type=float, default=0.75)
    a = ap.parse_args()
    labels = [json.loads(l) for l in open(a.labels)]
    rows = {}
    for line in open(a.results):
        r = json.loads(line)
        rows[r["frame"]] = r
    c, why = Counter(), Counter()
    for i, lab in enumerate(labels):
        if lab["label"] != "okay" or i not in rows:
            continue
        r = rows[i]
        ok = [h for h in lab["truth"]["hands"] if h["is_ok"] and h.get("role") != "patient"]
        if not ok:
            c["no technician OK hand in the truth"] += 1
            continue
        t = ok[0]
        best = max(r["hands"], key=lambda h: iou(h["box"], t["box"]), default=None)
        if best is None or iou(best["box"], t["box"]) < 0.3:
            c["not detected"] += 1
        elif best["patient"] or not best["technician"]:
            c["called the patient's"] += 1
            tb = lab["truth"]["bodies"][t["body"]]["box"]
            body = [b for b in r["bodies_and_bed"] if b["index"] == best["body_index"]]
            if not body:
                why["no body attached"] += 1
            elif iou(body[0]["box"], tb) > 0.5:
                why["its own body, called the patient"] += 1
            else:
                why["attached to a wrong body"] += 1
        elif not best.get("estimated"):
            c["not estimated"] += 1
        elif best["ok_score"] < a.threshold:
            c["score below %.2f" % a.threshold] += 1
        else:
            c["found"] += 1
    n = sum(c.values())
    print("okay frames: %d" % n)
    for k, v in c.most_common():
        print("  %-36s %4d  (%.1f %%)" % (k, v, 100.0 * v / max(1, n)))
    for k, v in why.most_common():
        print("      %-32s %4d" % (k, v))
    heads = {"ok head": lambda h: h["ok_score"], "hagrid ok": lambda h: h.get("hagrid_ok_prob", 0.0),
             "mean": lambda h: 0.5 * (h["ok_score"] + h.get("hagrid_ok_prob", 0.0))}
    for name, f in heads.items():
        line = "%-10s" % name
        for T in (0.5, 0.75, 0.9):
            tp = tn = npos = nneg = 0
            for i, lab in enumerate(labels):
                if i not in rows:
                    continue
                hs = [h for h in rows[i]["hands"] if h.get("technician") and h.get("estimated")]
                m = max([f(h) for h in hs], default=0.0)
                if lab["label"] == "okay":
                    npos += 1
                    tp += m >= T
                else:
                    nneg += 1
                    tn += m < T
            line += "  T=%.2f TP %.3f TN %.3f" % (T, tp / max(1, npos), tn / max(1, nneg))
        print(line)


if __name__ == "__main__":
    main()
