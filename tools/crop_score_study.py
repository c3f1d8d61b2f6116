#!/usr/bin/env python3
"""Image-level OK metrics of the ways to combine a hand's two crops' OK scores, from one
`gpos eval benchmark --dual-crops --results FILE` run: TP / TN at each --threshold and the AUC,
for the detector's crop alone, the landmark-refined crop alone (as --refine-crops), and the lower
(what --dual-crops uses), the mean and the higher of the two. The image-level score of a frame is
the highest combined score of its estimated technician hands (the paper's; eval benchmark's). A
hand whose refined crop was not used has one score, the same in every column.

  gpos eval benchmark --data data/bench_val_almost --models models --threads 1 --quiet \\
      --dual-crops --json runs/dual.json --results runs/dual_results.jsonl
  tools/crop_score_study.py runs/dual_results.jsonl --threshold 0.5 --threshold 0.6
"""
import argparse, json, sys

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("results", nargs="+", help="results JSON lines of gpos eval benchmark --dual-crops --results")
ap.add_argument("--threshold", type=float, action="append", help="OK thresholds (default 0.6)")
a = ap.parse_args()
thresholds = a.threshold or [0.6]

COMBINE = {
    "detector": lambda d, r: d,
    "refined": lambda d, r: r,
    "min (dual)": min,
    "mean": lambda d, r: 0.5 * (d + r),
    "max": max,
}


def auc(pos, neg):
    """Mann-Whitney AUC, ties counted half."""
    if not pos or not neg:
        return float("nan")
    allv = sorted([(s, 1) for s in pos] + [(s, 0) for s in neg])
    rank_sum, i = 0.0, 0
    while i < len(allv):
        j = i
        while j < len(allv) and allv[j][0] == allv[i][0]:
            j += 1
        r = 0.5 * (i + 1 + j)  # mean 1-based rank of the tie group
        rank_sum += r * sum(1 for k in range(i, j) if allv[k][1] == 1)
        i = j
    return (rank_sum - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg))


frames = []
for path in a.results:
    try:
        lines = open(path).read().splitlines()
    except OSError as e:
        sys.exit("%s: %s" % (path, e))
    for n, line in enumerate(lines, 1):
        try:
            f = json.loads(line)
            label = f["label"]
        except (ValueError, KeyError) as e:
            sys.exit("%s line %d: not a result line of gpos eval benchmark --results (%s)" % (path, n, e))
        pairs, dual_seen = [], False
        for h in f.get("hands", []):
            if not (h.get("estimated") and h.get("technician")):
                continue
            if "ok_score_detector_crop" in h:
                dual_seen = True
            d = h.get("ok_score_detector_crop", h["ok_score"])
            r = h.get("ok_score_refined_crop", h["ok_score"])
            pairs.append((d, r))
        frames.append((label == "okay", pairs, dual_seen))
if not any(dual for _, _, dual in frames):
    sys.exit("no hand has ok_score_detector_crop: were the results written with --dual-crops?")

print("%d frames (%d okay) from %s" % (len(frames), sum(o for o, _, _ in frames), ", ".join(a.results)))
header = "%-11s" % "scores" + "".join("  TP@%-4g TN@%-4g" % (t, t) for t in thresholds) + "   AUC"
print(header)
for name, f in COMBINE.items():
    score = [(okay, max([f(d, r) for d, r in pairs], default=0.0)) for okay, pairs, _ in frames]
    pos = [s for o, s in score if o]
    neg = [s for o, s in score if not o]
    row = "%-11s" % name
    for t in thresholds:
        tp = sum(s >= t for s in pos) / len(pos) if pos else float("nan")
        tn = sum(s < t for s in neg) / len(neg) if neg else float("nan")
        row += "  %7.3f %7.3f" % (tp, tn)
    print(row + "   %.3f" % auc(pos, neg))
