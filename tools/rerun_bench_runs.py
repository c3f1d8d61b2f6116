#!/usr/bin/env python3
"""Rerun the runs of earlier `gpos bench scenarios` batches with another gpos binary, the way the
bench runs them (`gpos run --source SRC --table sim --threads 1`: the simulated table, the duty
cycle on), and compare the motions run by run: a paired regression check of a rule change on the
very scenes it was measured on before.

Reads the "runs" of each bench JSON (`--json FILE` of `gpos bench scenarios`), keeps those whose
scenario is in --scenarios (default: the negative scenarios a workflow rule can change: two_ok,
almost_ok, coil_adjust), each source once, and runs them --jobs at a time. Prints one line per run
(the source, the motions before, the motions now), then the totals; exits 1 when a run moved now
that did not before (a new motion), 2 on a usage or run error. Each run's audit.jsonl and
summary.json are kept under --out/NAME (the annotated video is deleted: it is large).

  tools/rerun_bench_runs.py --gpos build/bin/gpos --out runs/rerun_negE runs/s16/bs_neg*.json
  tools/rerun_bench_runs.py --gpos build/bin/gpos --scenarios patient_ok --out runs/rerun_pok \\
      runs/s16/bs_pok1000.json
  tools/rerun_bench_runs.py --flag=--refine-crops --out runs/rerun_refine runs/s16/bs_neg*.json
"""
import argparse, concurrent.futures, json, os, subprocess, sys, time

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("bench_json", nargs="+", help="JSON files written by gpos bench scenarios --json")
ap.add_argument("--gpos", default="build/bin/gpos", help="the gpos binary to run (default build/bin/gpos)")
ap.add_argument("--out", required=True, help="folder for the runs' audit.jsonl and summary.json")
ap.add_argument("--scenarios", default="two_ok,almost_ok,coil_adjust",
                help="comma list of scenario names to rerun (default two_ok,almost_ok,coil_adjust)")
ap.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2: this machine's cores)")
ap.add_argument("--models", default="models", help="models folder (default models)")
ap.add_argument("--flag", action="append", default=[], metavar="FLAG",
                help="one more gpos run option for every run, repeatable (e.g. --flag=--refine-crops)")
a = ap.parse_args()


def die(msg):
    print(msg, file=sys.stderr)
    sys.exit(2)


if a.jobs < 1:
    die("--jobs must be >= 1, got %d" % a.jobs)
if not os.access(a.gpos, os.X_OK):
    die("--gpos %s: not an executable" % a.gpos)
wanted = [s for s in a.scenarios.split(",") if s]
if not wanted:
    die("--scenarios names no scenario")

jobs, seen = [], set()
for path in a.bench_json:
    try:
        runs = json.load(open(path))["runs"]
    except (OSError, ValueError, KeyError) as e:
        die("%s: not a bench scenarios JSON with \"runs\" (%s)" % (path, e))
    for r in runs:
        if r.get("scenario") in wanted and r["source"] not in seen:
            seen.add(r["source"])
            jobs.append((r["source"], int(r.get("motions", 0))))
if not jobs:
    die("no run of %s in %s" % (",".join(wanted), ", ".join(a.bench_json)))
os.makedirs(a.out, exist_ok=True)


def run(job):
    src, before = job
    name = src.split(":", 1)[1].replace("?seed=", "_").replace("&", "_").replace("=", "")
    out = os.path.join(a.out, name)
    p = subprocess.run([a.gpos, "run", "--source", src, "--table", "sim", "--threads", "1", "--quiet",
                        "--models", a.models, "--out", out] + a.flag, capture_output=True, text=True)
    try:
        now = int(json.load(open(os.path.join(out, "summary.json")))["motions"])
    except (OSError, ValueError, KeyError):
        return src, before, None, (p.stderr.strip().splitlines() or ["no summary.json"])[-1]
    try:
        os.remove(os.path.join(out, "annotated.avi"))
    except OSError:
        pass
    return src, before, now, ""


t0, done, new, fixed, failed, moved_before, moved_now = time.time(), 0, [], [], [], 0, 0
with concurrent.futures.ThreadPoolExecutor(a.jobs) as ex:
    for src, before, now, err in ex.map(run, jobs):
        done += 1
        el = time.time() - t0
        eta = el / done * (len(jobs) - done)
        if now is None:
            failed.append(src)
            print("%-40s before %d  now ERROR %s   [%d/%d, ETA %.0f s]" % (src, before, err, done, len(jobs), eta), flush=True)
            continue
        moved_before += before > 0
        moved_now += now > 0
        if now > 0 and before == 0:
            new.append(src)
        if before > 0 and now == 0:
            fixed.append(src)
        print("%-40s before %d  now %d   [%d/%d, ETA %.0f s]" % (src, before, now, done, len(jobs), eta), flush=True)
print("%d runs (%s) in %.0f s: moved before %d, now %d; new motions: %s; no longer moving: %s; failed: %s" % (
    len(jobs), ",".join(wanted), time.time() - t0, moved_before, moved_now, " ".join(new) or "none",
    " ".join(fixed) or "none", " ".join(failed) or "none"))
sys.exit(2 if failed else 1 if new else 0)
