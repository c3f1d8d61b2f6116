#!/usr/bin/env python3
"""Rewrites models/manifest.json with the sha256 of the shipped files (run from the repository root
after replacing a model; then record its outputs with
GPOS_UPDATE_MODEL_GOLDENS=1 build/tests/shipped_models_test)."""
import hashlib, json

def sha(p):
    return hashlib.sha256(open(p, "rb").read()).hexdigest()

m = {"models": [{"name": "detector", "task": "detector", "card": "detector.md", "golden": "detector.golden.json",
                 "files": {"onnx": {"path": "detector.onnx", "sha256": sha("models/detector.onnx"), "backend": "opencv"},
                           "pt": {"path": "detector.pt", "sha256": sha("models/detector.pt"), "backend": "torch"}}}]}
json.dump(m, open("models/manifest.json", "w"), indent=2)
print(json.dumps(m, indent=2))
