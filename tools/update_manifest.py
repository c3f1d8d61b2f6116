#!/usr/bin/env python3
"""Rewrites models/manifest.json with the sha256 of the shipped files (run from the repository root
after replacing a model; then record its outputs with
GPOS_UPDATE_MODEL_GOLDENS=1 build/tests/shipped_models_test)."""
import hashlib, json, os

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
m = {"models": models}
json.dump(m, open("models/manifest.json", "w"), indent=2)
print(json.dumps(m, indent=2))
