#include "gpos/pipeline/model_set.h"

#include <filesystem>

namespace gpos::pipeline {

namespace fs = std::filesystem;

Json ModelSet::ToJson() const {
  auto f = [](const ModelFile& m) { return Json{{"path", m.path}, {"sha256", m.sha256}}; };
  return Json{{"detector", f(detector)},
              {"landmarks", f(landmarks)},
              {"pose", f(pose)},
              {"backend", backend},
              {"ok_threshold", ok_threshold}};
}

StatusOr<ModelSet> FindModelSet(const std::string& models_dir, const std::string& backend,
                                bool verify_checksums) {
  if (backend != "opencv" && backend != "torch")
    return InvalidArgumentError("models: backend '" + backend + "' is not one of opencv, torch");
  const std::string key = backend == "opencv" ? "onnx" : "pt";
  const fs::path dir(models_dir);
  if (!fs::is_directory(dir)) return NotFoundError("models: " + models_dir + " is not a folder");
  ModelSet set;
  set.backend = backend;
  const fs::path manifest_path = dir / "manifest.json";
  if (!fs::exists(manifest_path)) {
    if (verify_checksums)
      return NotFoundError(
          "models: " + manifest_path.string() +
          " is missing, so the models' checksums cannot be checked (tools/update_manifest.py "
          "writes it; --no-verify-models runs unchecked models on purpose)");
    set.detector.path = (dir / ("detector." + key)).string();
    set.landmarks.path = (dir / ("landmarks." + key)).string();
    set.pose.path = (dir / ("pose." + key)).string();
  } else {
    GPOS_ASSIGN_OR_RETURN(Json manifest, ReadJsonFile(manifest_path.string()));
    if (!manifest.is_object() || !manifest.contains("models") || !manifest["models"].is_array())
      return InvalidArgumentError("models: " + manifest_path.string() + ": no \"models\" list");
    auto find = [&](const std::string& name, ModelFile* out) -> Status {
      for (const Json& e : manifest["models"]) {
        if (!e.is_object() || e.value("name", "") != name) continue;
        if (!e.contains("files") || !e["files"].is_object() || !e["files"].contains(key) ||
            !e["files"][key].is_object() || !e["files"][key].contains("path") ||
            !e["files"][key]["path"].is_string())
          return InvalidArgumentError("models: " + manifest_path.string() + ": model \"" + name +
                                      "\" has no files." + key + ".path");
        const Json& f = e["files"][key];
        out->path = (dir / f["path"].get<std::string>()).string();
        if (verify_checksums) {
          if (!f.contains("sha256") || !f["sha256"].is_string() ||
              f["sha256"].get<std::string>().size() != 64)
            return InvalidArgumentError("models: " + manifest_path.string() + ": model \"" + name +
                                        "\" files." + key + " has no 64-digit sha256");
          out->sha256 = f["sha256"].get<std::string>();
        }
        return OkStatus();
      }
      return InvalidArgumentError("models: " + manifest_path.string() + " lists no model named \"" +
                                  name + "\"");
    };
    GPOS_RETURN_IF_ERROR(find("detector", &set.detector));
    GPOS_RETURN_IF_ERROR(find("landmarks", &set.landmarks));
    GPOS_RETURN_IF_ERROR(find("pose", &set.pose));
    for (const Json& e : manifest["models"]) {
      if (!e.is_object() || e.value("name", "") != "pose" || !e.contains("ok_threshold")) continue;
      const Json& t = e["ok_threshold"];
      if (!t.is_number() || !(t.get<double>() > 0 && t.get<double>() < 1))
        return InvalidArgumentError("models: " + manifest_path.string() +
                                    ": model \"pose\" ok_threshold must be a number in (0, 1), got " + t.dump());
      set.ok_threshold = t.get<double>();
    }
  }
  for (const ModelFile* m : {&set.detector, &set.landmarks, &set.pose})
    if (!fs::exists(m->path)) return NotFoundError("models: " + m->path + " does not exist");
  return set;
}

}  // namespace gpos::pipeline
