// gpos/pipeline/model_set.h: the shipped model files the runtime pipeline loads, found through the
// models folder's manifest.json (tools/update_manifest.py writes it; each model card records the
// same sha256), so that every model is checked against its recorded checksum before anything runs.
//
//   manifest.json: {"models": [{"name": "detector", "files": {"onnx": {"path": "detector.onnx",
//                  "sha256": "..."}, "pt": {...}}}, {"name": "landmarks", ...}, {"name": "pose",
//                  ...}]}
//
// backend "opencv" picks the ONNX files (the real-time path), "torch" the training checkpoints
// (debugging, the reference). Failure modes: no manifest.json (kNotFound, saying checksums cannot
// be checked; pass verify_checksums = false to run unchecked models on purpose), a manifest that is
// not JSON or lacks a model or its file entry (kInvalidArgument naming the entry), a listed file
// that is missing (kNotFound). The checksums themselves are compared by the stages on load.
//
//   GPOS_ASSIGN_OR_RETURN(ModelSet m, FindModelSet("models", "opencv"));
//   HandDetectorOptions o; o.model_path = m.detector.path; o.expected_sha256 = m.detector.sha256;
#pragma once

#include <string>

#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::pipeline {

struct ModelFile {
  std::string path;    // absolute or relative to the working directory
  std::string sha256;  // "" = not checked
};

struct ModelSet {
  ModelFile detector, landmarks, pose;
  std::string backend;  // "opencv" | "torch"
  // The pose model's OK operating point: the manifest's "ok_threshold" of the "pose" entry, chosen
  // on a validation benchmark and recorded in its model card (0.5 when the manifest has none).
  double ok_threshold = 0.5;
  // {"detector": {"path", "sha256"}, ...} for logs and result files.
  Json ToJson() const;
};

// backend: "opencv" (ONNX files) or "torch" (.pt checkpoints).
StatusOr<ModelSet> FindModelSet(const std::string& models_dir, const std::string& backend,
                                bool verify_checksums = true);

}  // namespace gpos::pipeline
