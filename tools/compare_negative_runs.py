#!/usr/bin/env python3
"""Compare two folders of the same negative runs (two `tools/rerun_bench_runs.py --out` folders, or
two `gpos bench scenarios --out` folders named alike) run by run, from each run's audit.jsonl and
summary.json: motions, dwells started ("pending" events), the longest dwell reached (the largest
dwell_s of a cancellation, 3.0 for a confirmation) and confirmations. A run that moved in one and
not the other is the headline; a dwell of 1.5 s or more on a negative scene is how close it came.

Prints the runs that differ (motions, confirmations, or the longest dwell by 1.5 s or more), then per
scenario: runs that moved, dwells started, runs with a dwell >= 1.5 s, runs confirmed, A then B.
Exits 1 when B has a run that moved and A's same run did not, 2 on a usage error.

  tools/compare_negative_runs.py runs/s17/negE runs/s18/negR
"""
import argparse, collections, json, os, sys

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("a", help="the reference folder (one sub-folder per run)")
ap.add_argument("b", help="the folder to compare with it")
args = ap.parse_args()


def stats(d):
    if not os.path.isdir(d):
        print("%s: not a folder" % d, file=sys.stderr)
        sys.exit(2)
    out = {}
    for n in os.listdir(d):
        audit, summary = os.path.join(d, n, "audit.jsonl"), os.path.join(d, n, "summary.json")
        if not (os.path.exists(audit) and os.path.exists(summary)):
            continue
        starts, longest, conf = 0, 0.0, 0
        for line in open(audit):
            r = json.loads(line)
            if r.get("record") != "event":
                continue
            if r["kind"] == "pending":
                starts += 1
            elif r["kind"] == "cancelled":
                longest = max(longest, float(r.get("evidence", {}).get("dwell_s") or 0))
            elif r["kind"] == "confirmed":
                conf += 1
                longest = max(longest, 3.0)
        out[n] = (int(json.load(open(summary)).get("motions", 0)), starts, longest, conf)
    return out


A, B = stats(args.a), stats(args.b)
common = sorted(set(A) & set(B))
if not common:
    print("no run of the same name in %s and %s" % (args.a, args.b), file=sys.stderr)
    sys.exit(2)
agg = collections.defaultdict(lambda: [0] * 8)
new = []
for n in common:
    a, b = A[n], B[n]
    scenario = n.rsplit("_", 1)[0] if n.rsplit("_", 1)[-1].isdigit() else n
    g = agg[scenario]
    for i, (x, y) in enumerate(((a[0] > 0, b[0] > 0), (a[1], b[1]), (a[2] >= 1.5, b[2] >= 1.5), (a[3] > 0, b[3] > 0))):
        g[2 * i] += x
        g[2 * i + 1] += y
    if b[0] > 0 and a[0] == 0:
        new.append(n)
    if a[0] != b[0] or a[3] != b[3] or abs(a[2] - b[2]) >= 1.5:
        print("%-28s A: motions %d, dwells %3d, longest %.1f s, confirmed %d | B: motions %d, dwells %3d, longest %.1f s, confirmed %d"
              % ((n,) + a + b))
print("%d runs in both (A %s, B %s)" % (len(common), args.a, args.b))
for k in sorted(agg):
    g = agg[k]
    print("%-14s moved %d -> %d | dwells started %d -> %d | with a dwell >= 1.5 s %d -> %d | confirmed %d -> %d" % ((k,) + tuple(g)))
print("new motions in B: %s" % (" ".join(new) or "none"))
sys.exit(1 if new else 0)
