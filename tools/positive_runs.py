#!/usr/bin/env python3
"""Run the fixed set of positive scenario runs (and the scenes that still moved) with one gpos
binary and one models folder, the way sessions 17 and 18 measured every change of the workflow,
the crops or the models: no table (a confirmation is the end of a run), every frame processed.

The set: seeds 1-24 of ok_hold, two_technicians, partial_occlusion, dark_room in turn; ok_hold
200001-200004 held 9.9 s (`hold=9.9`); and the two scenes that moved with hand models v4
(two_ok 104004, almost_ok 100243), which must not confirm. Each run is

  gpos run --source SRC --models MODELS --limit 420 --no-duty-cycle --quiet --out OUT/NAME [FLAGS]

with the annotated video deleted afterwards (it is large). Then one line per run and the totals:
the positives confirmed (a `confirmed` event in audit.jsonl), the median of their
confirmed_target_error_mm (summary.json), the cancellations by reason, and whether each of the
two scenes confirmed. Exits 1 when one of those two confirmed, 2 on a usage or run error.

  tools/positive_runs.py --out runs/pos_now
  tools/positive_runs.py --gpos /tmp/gpos_old --out runs/pos_old --flag=--refine-crops
  tools/positive_runs.py --summary runs/pos_now runs/pos_old     # only summarise earlier runs
"""
import argparse, collections, concurrent.futures, json, os, subprocess, sys, time

KINDS = ["ok_hold", "two_technicians", "partial_occlusion", "dark_room"]
HAZARDS = [("two_ok_104004", "sim:two_ok?seed=104004"), ("almost_ok_100243", "sim:almost_ok?seed=100243")]


def sources():
    out = list(HAZARDS)
    for s in range(1, 25):
        k = KINDS[(s - 1) % 4]
        out.append(("%s_%d" % (k, s), "sim:%s?seed=%d" % (k, s)))
    for s in range(200001, 200005):
        out.append(("probe_ok_hold_%d" % s, "sim:ok_hold?seed=%d&hold=9.9" % s))
    return out


def summarise(d):
    conf, errs, reasons, hazards, names = 0, [], collections.Counter(), {}, []
    for n in sorted(os.listdir(d)):
        audit, summary = os.path.join(d, n, "audit.jsonl"), os.path.join(d, n, "summary.json")
        if not (os.path.exists(audit) and os.path.exists(summary)):
            continue
        confirmed = False
        for line in open(audit):
            r = json.loads(line)
            if r.get("record") != "event":
                continue
            if r["kind"] == "cancelled":
                reasons[r.get("reason")] += 1
            confirmed = confirmed or r["kind"] == "confirmed"
        if n in dict(HAZARDS):
            hazards[n] = confirmed
            continue
        if confirmed:
            conf += 1
            names.append(n)
            e = json.load(open(summary)).get("confirmed_target_error_mm")
            if e is not None:
                errs.append(e)
    errs.sort()
    med = "%.2f mm" % errs[len(errs) // 2] if errs else "-"
    print("%s: %d positives confirmed (%s), target error median %s over %d" % (d, conf, " ".join(names) or "none", med, len(errs)))
    print("  cancellations: %s" % ", ".join("%s %d" % kv for kv in reasons.most_common()))
    print("  scenes that must not confirm: %s" % ", ".join("%s %s" % (k, "CONFIRMED" if v else "not confirmed") for k, v in sorted(hazards.items())))
    return any(hazards.values())


ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("--gpos", default="build/bin/gpos", help="the gpos binary (default build/bin/gpos)")
ap.add_argument("--models", default="models", help="models folder (default models)")
ap.add_argument("--out", help="folder for the runs (one sub-folder per run)")
ap.add_argument("--flag", action="append", default=[], metavar="FLAG",
                help="one more gpos run option for every run, repeatable (e.g. --flag=--refine-crops)")
ap.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2: this machine's cores)")
ap.add_argument("--only", default="", help="comma list of run names to run (default: all 30)")
ap.add_argument("--summary", nargs="+", metavar="DIR", help="only summarise these earlier --out folders")
a = ap.parse_args()

if a.summary:
    bad = False
    for d in a.summary:
        if not os.path.isdir(d):
            print("--summary %s: not a folder" % d, file=sys.stderr)
            sys.exit(2)
        bad = summarise(d) or bad
    sys.exit(1 if bad else 0)
if not a.out:
    print("--out is required (or --summary DIR...)", file=sys.stderr)
    sys.exit(2)
if a.jobs < 1:
    print("--jobs must be >= 1, got %d" % a.jobs, file=sys.stderr)
    sys.exit(2)
if not os.access(a.gpos, os.X_OK):
    print("--gpos %s: not an executable" % a.gpos, file=sys.stderr)
    sys.exit(2)
runs = sources()
if a.only:
    wanted = set(x for x in a.only.split(",") if x)
    unknown = wanted - set(n for n, _ in runs)
    if unknown:
        print("--only: no run named %s" % ", ".join(sorted(unknown)), file=sys.stderr)
        sys.exit(2)
    runs = [r for r in runs if r[0] in wanted]
os.makedirs(a.out, exist_ok=True)


def run(job):
    name, src = job
    d = os.path.join(a.out, name)
    p = subprocess.run([a.gpos, "run", "--source", src, "--models", a.models, "--limit", "420", "--no-duty-cycle",
                        "--quiet", "--out", d] + a.flag, capture_output=True, text=True)
    try:
        os.remove(os.path.join(d, "annotated.avi"))
    except OSError:
        pass
    return name, p.returncode, (p.stderr.strip().splitlines() or [""])[-1]


t0, failed = time.time(), []
with concurrent.futures.ThreadPoolExecutor(a.jobs) as ex:
    for i, (name, rc, err) in enumerate(ex.map(run, runs), 1):
        el = time.time() - t0
        print("%-26s %s   [%d/%d, ETA %.0f s]" % (name, "ok" if rc == 0 else "ERROR " + err, i, len(runs),
                                                  el / i * (len(runs) - i)), flush=True)
        if rc != 0:
            failed.append(name)
print("%d runs in %.0f s" % (len(runs), time.time() - t0))
bad = summarise(a.out)
sys.exit(2 if failed else 1 if bad else 0)
