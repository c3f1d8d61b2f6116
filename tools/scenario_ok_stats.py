#!/usr/bin/env python3
"""Per-run OK-score statistics of the technician hands over a scenario's hold, from the
results.jsonl that `gpos run --out DIR` writes (one DIR per run, any number of DIRs).

For each run, over the frames with T0 <= t <= T1 (default 2.3-13.5 s: a positive scenario's hold
after its first 0.5 s): the share of frames whose best technician hand (highest OK score) scores
>= --threshold, the share that is also eligible for a dwell (a depth target, >= 30 % valid depth,
>= 30 mm above the surface: SAFETY 7-8), the share that scores OK without being eligible, the
quartiles of the best score, and the tracks that hand was on.

  for s in 1 5; do gpos run --source "sim:ok_hold?seed=$s" --limit 420 --no-duty-cycle --quiet \\
      --out runs/okstats/ok_hold_$s; done
  tools/scenario_ok_stats.py runs/okstats/*
"""
import argparse, collections, json, os, statistics

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("runs", nargs="+", help="folders written by gpos run --out")
ap.add_argument("--t0", type=float, default=2.3, help="first time, s (default 2.3)")
ap.add_argument("--t1", type=float, default=13.5, help="last time, s (default 13.5)")
ap.add_argument("--threshold", type=float, default=0.5, help="OK threshold (default 0.5, v3's)")
a = ap.parse_args()
print("%-34s %6s %7s %7s %9s %5s %5s %5s  %s" % ("run", "frames", "ok", "elig", "ok_no_dep", "q25", "med", "q75", "tracks"))
for d in a.runs:
    path = os.path.join(d, "results.jsonl")
    if not os.path.exists(path):
        raise SystemExit("%s: no results.jsonl (write it with gpos run --out %s)" % (d, d))
    w = [r for r in map(json.loads, open(path)) if a.t0 <= r["t_s"] <= a.t1]
    if len(w) < 2:
        raise SystemExit("%s: fewer than 2 frames in %.1f-%.1f s" % (d, a.t0, a.t1))
    best, tracks, elig, nodep = [], collections.Counter(), 0, 0
    for r in w:
        hs = [h for h in r["hands"] if h.get("technician") and "ok_score" in h]
        if not hs:
            best.append(0.0)
            continue
        h = max(hs, key=lambda h: h["ok_score"])
        best.append(h["ok_score"])
        tracks[h["track_id"]] += 1
        if h["ok_score"] >= a.threshold:
            dep = h.get("depth") or {}
            if (h.get("target_source") == "depth" and dep.get("valid_fraction", 0) >= 0.3
                    and (h.get("hand_height_mm") or 0) >= 30):
                elig += 1
            else:
                nodep += 1
    n = len(w)
    q = statistics.quantiles(best, n=4)
    print("%-34s %6d %7.2f %7.2f %9.2f %5.2f %5.2f %5.2f  %s" % (
        os.path.basename(os.path.normpath(d)), n, sum(b >= a.threshold for b in best) / n, elig / n, nodep / n,
        q[0], q[1], q[2], tracks.most_common(3)))
