#!/usr/bin/env python3
"""Replay the workflow's weak-second-OK rule (ConfirmationOptions weak_second_ok_*, SAFETY 7;
docs/system.md "A second operator") offline on the results.jsonl that `gpos run --out DIR`
writes, for chosen parameters, to see what a setting would flag before changing it.

For every frame: if a technician hand shows the OK (ok and ok_score >= --ok-threshold), the best
one is the lead, and the frame has a weak second OK when another hand scores >= --threshold and
is a technician's, or the patient's with hand_height_mm in [--min-height, --max-height]. A frame
is flagged when at least --fraction of the last --frames frames had one (frames without a lead
count as without). Prints, per run, the lead-OK frames, the flagged ones and the first flagged
time. The machine itself (gpos/workflow/confirmation.cc) is the reference; this is its model.

  for s in 1 2; do gpos run --source "sim:two_technicians?seed=$s" --limit 420 --no-duty-cycle \\
      --quiet --out runs/replay/tt_$s; done
  tools/second_ok_replay.py runs/replay/* --threshold 0.15 --frames 15 --fraction 0.6
"""
import argparse, json, os, sys

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("runs", nargs="+", help="folders written by gpos run --out")
ap.add_argument("--threshold", type=float, default=0.15, help="weak OK score (default 0.15)")
ap.add_argument("--frames", type=int, default=15, help="window, frames (default 15)")
ap.add_argument("--fraction", type=float, default=0.6, help="share of the window (default 0.6)")
ap.add_argument("--ok-threshold", type=float, default=0.5, help="the lead's OK threshold (default 0.5)")
ap.add_argument("--min-height", type=float, default=30.0, help="raised patient-marked hand, mm (default 30)")
ap.add_argument("--max-height", type=float, default=400.0, help="... up to, mm (default 400)")
a = ap.parse_args()
if a.frames < 1 or not 0 < a.fraction <= 1:
    print("need --frames >= 1 and 0 < --fraction <= 1", file=sys.stderr)
    sys.exit(2)
print("%-40s %9s %8s %8s" % ("run", "lead_ok", "flagged", "first_s"))
for d in a.runs:
    path = os.path.join(d, "results.jsonl")
    if not os.path.exists(path):
        print("%s: no results.jsonl (write it with gpos run --out %s)" % (d, d), file=sys.stderr)
        sys.exit(2)
    history, lead_frames, flagged, first = [], 0, 0, None
    for r in map(json.loads, open(path)):
        hands = [h for h in r["hands"] if h.get("estimated") and h.get("ok_score") is not None]
        tech = [h for h in hands if h.get("technician") and h.get("ok") and h["ok_score"] >= a.ok_threshold]
        if not tech:
            history.append(False)
            history = history[-a.frames:]
            continue
        lead = max(tech, key=lambda h: h["ok_score"])
        weak = any(h is not lead and h["ok_score"] >= a.threshold and
                   (h.get("technician") or (h.get("hand_height_mm") is not None and
                                            a.min_height <= h["hand_height_mm"] <= a.max_height))
                   for h in hands)
        history.append(weak)
        history = history[-a.frames:]
        lead_frames += 1
        if weak and len(history) == a.frames and sum(history) >= a.fraction * a.frames:
            flagged += 1
            if first is None:
                first = r["t_s"]
    print("%-40s %9d %8d %8s" % (os.path.basename(d.rstrip("/")), lead_frames, flagged,
                                 "%.2f" % first if first is not None else "-"))
