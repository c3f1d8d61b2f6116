#!/usr/bin/env python3
"""Rewrites models/manifest.json with the sha256 of the shipped files (run from the repository root
after replacing a model; then record its outputs with
GPOS_UPDATE_MODEL_GOLDENS=1 build/tests/shipped_models_test)."""
import argparse, hashlib, json, os

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("--ok-threshold", type=float, default=None,
                help="the pose model's OK operating point (default: keep the manifest's, else none = 0.5)")
args = ap.parse_args()
old = {}
if os.path.exists("models/manifest.json"):
    old = {m["name"]: m for m in json.load(open("models/manifest.json")).get("models", [])}

def sha(p):
    return hashlib.sha256(open(p, "rb").read()).hexdigest()

def entry(name, task, card, golden):
    files = {}
    for kind, ext, backend in (("onnx", "onnx", "opencv"), ("pt", "pt", "torch")):
        p = "models/%s.%s" % (name, ext)
        if os.path.exists(p):
            files[kind] = {"path": "%s.%s" % (name, ext), "sha256": sha(p), "backend": backend}
    return {"name": name, "task": task, "card": card, "golden": golden, "files": files}

models = [entry("detector", "detector", "detector.md", "detector.golden.json")]
# The hand models share one card and one golden file (they run chained: landmarks -> pose).
for name in ("landmarks", "pose"):
    if os.path.exists("models/%s.onnx" % name):
        models.append(entry(name, name, "hands.md", "hands.golden.json"))
for m in models:
    if m["name"] == "pose":
        t = args.ok_threshold if args.ok_threshold is not None else old.get("pose", {}).get("ok_threshold")
        if t is not None:
            assert 0 < t < 1, "--ok-threshold must be in (0, 1)"
            m["ok_threshold"] = t
m = {"models": models}
json.dump(m, open("models/manifest.json", "w"), indent=2)
print(json.dumps(m, indent=2))
