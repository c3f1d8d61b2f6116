// gpos/io/recording.cc: RecordingWriter (write to DIR.partial, rename on Finish) and
// RecordingReader (validate the indexes on Open, decode and check images on Read).
#include "gpos/io/recording.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "gpos/core/time.h"
#include "gpos/io/image_io.h"

namespace gpos::io {
namespace fs = std::filesystem;
namespace {

using OrderedJson = nlohmann::ordered_json;

// Compact JSON that never throws: invalid UTF-8 (a Latin-1 path in "source") becomes U+FFFD.
template <typename J>
std::string Dump(const J& j) {
  return j.dump(-1, ' ', false, J::error_handler_t::replace);
}

// "runs/rec1/" -> "runs/rec1"; rejects "", ".", ".." and "/".
StatusOr<std::string> CleanDir(const std::string& dir) {
  fs::path p = fs::path(dir).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();
  const std::string name = p.filename().string();
  if (name.empty() || name == "." || name == "..")
    return InvalidArgumentError("'" + dir + "' must name a recording folder (not '.', '..' or '/')");
  return p.string();
}

std::string ImageName(const char* folder, size_t index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%s/%06zu.png", folder, index);
  return buf;
}

std::string SizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// A frame file path from frames.jsonl: relative, inside the recording.
Status CheckRelative(const std::string& rel, const std::string& where) {
  fs::path p(rel);
  if (rel.empty() || p.is_absolute()) {
    return InvalidArgumentError(where + ": image path '" + rel + "' must be relative to the recording folder");
  }
  for (const auto& part : p) {
    if (part == "..") return InvalidArgumentError(where + ": image path '" + rel + "' leaves the recording folder");
  }
  return OkStatus();
}

StatusOr<int64_t> IntField(const Json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) return InvalidArgumentError(where + ": missing key \"" + key + "\"");
  const Json& v = j[key];
  if (!v.is_number_integer()) return InvalidArgumentError(where + ": \"" + key + "\" must be an integer, got " + Dump(v));
  if (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(INT64_MAX))
    return InvalidArgumentError(where + ": \"" + key + "\" is out of range, got " + Dump(v));
  return v.get<int64_t>();
}

StatusOr<bool> BoolField(const Json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) return InvalidArgumentError(where + ": missing key \"" + key + "\"");
  if (!j[key].is_boolean()) return InvalidArgumentError(where + ": \"" + key + "\" must be true or false, got " + Dump(j[key]));
  return j[key].get<bool>();
}

StatusOr<std::optional<TableState>> TableFromJson(const Json& j, const std::string& where) {
  if (j.is_null()) return std::optional<TableState>();
  if (!j.is_object()) return InvalidArgumentError(where + ": \"table\" must be an object or null");
  TableState t;
  for (auto [key, out] : {std::pair<const char*, double*>{"position_mm", &t.position_mm},
                          std::pair<const char*, double*>{"height_mm", &t.height_mm}}) {
    if (!j.contains(key) || !j[key].is_number())
      return InvalidArgumentError(where + ": \"table\" needs a number \"" + key + "\"");
    *out = j[key].get<double>();
  }
  return std::optional<TableState>(t);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// RecordingWriter

RecordingWriter::RecordingWriter(std::string dir, RecordingInfo info, bool overwrite)
    : dir_(std::move(dir)), partial_dir_(dir_ + ".partial"), info_(std::move(info)), overwrite_(overwrite) {}

StatusOr<std::unique_ptr<RecordingWriter>> RecordingWriter::Create(const std::string& dir_arg,
                                                                   const RecordingInfo& info,
                                                                   bool overwrite) {
  GPOS_ASSIGN_OR_RETURN(std::string dir, CleanDir(dir_arg));
  Status s = info.camera.Validate();
  if (!s.ok()) return s.WithContext(dir + ": camera");
  s = ValidateRigid(info.T_scanner_from_camera.matrix());
  if (!s.ok()) return s.WithContext(dir + ": T_scanner_from_camera");

  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!overwrite) return AlreadyExistsError(dir + ": already exists (use overwrite to replace it)");
    if (!fs::is_directory(dir, ec)) return FailedPreconditionError(dir + ": exists and is not a folder; refusing to overwrite it");
    if (!fs::exists(fs::path(dir) / "recording.json", ec) && !fs::is_empty(dir, ec)) {
      return FailedPreconditionError(dir + ": refusing to overwrite a folder that is not a gpos recording "
                                           "(it has files but no recording.json)");
    }
  }
  std::unique_ptr<RecordingWriter> w(new RecordingWriter(dir, info, overwrite));
  fs::remove_all(w->partial_dir_, ec);  // stale leftovers of a crashed writer
  if (ec) return UnavailableError(w->partial_dir_ + ": cannot remove stale folder: " + ec.message());
  for (const char* sub : {"color", "depth"}) {
    fs::create_directories(fs::path(w->partial_dir_) / sub, ec);
    if (ec) return UnavailableError(w->partial_dir_ + ": cannot create folder: " + ec.message());
  }
  w->frames_out_.open(w->partial_dir_ + "/frames.jsonl", std::ios::binary | std::ios::trunc);
  if (!w->frames_out_) return UnavailableError(w->partial_dir_ + "/frames.jsonl: cannot open for writing");
  if (info.has_truth) {
    w->truth_out_.open(w->partial_dir_ + "/truth.jsonl", std::ios::binary | std::ios::trunc);
    if (!w->truth_out_) return UnavailableError(w->partial_dir_ + "/truth.jsonl: cannot open for writing");
  }
  w->created_utc_ = NowUtcIso8601();
  return w;
}

RecordingWriter::~RecordingWriter() {
  if (finished_) return;
  frames_out_.close();
  truth_out_.close();
  std::error_code ec;
  fs::remove_all(partial_dir_, ec);
}

Status RecordingWriter::Broken(Status s) {
  broken_ = true;
  return s;
}

Status RecordingWriter::Append(const Frame& frame, const Json* truth) {
  if (finished_) return FailedPreconditionError(dir_ + ": Append() after Finish()");
  if (broken_) return FailedPreconditionError(dir_ + ": writer failed earlier; the recording is abandoned");
  const std::string what = "frame " + std::to_string(frame.id) + " (index " + std::to_string(frame_count_) +
                           ") of " + dir_;
  GPOS_RETURN_IF_ERROR(ValidateFrame(frame, what));
  if (frame.color.cols != info_.camera.width_px || frame.color.rows != info_.camera.height_px) {
    return InvalidArgumentError(what + ": colour is " + SizeText(frame.color.cols, frame.color.rows) +
                                " but the camera is " + SizeText(info_.camera.width_px, info_.camera.height_px));
  }
  if (last_id_ && frame.id <= *last_id_) {
    return InvalidArgumentError(what + ": frame id " + std::to_string(frame.id) +
                                " is not greater than the previous id " + std::to_string(*last_id_));
  }
  if (last_t_ && frame.timestamp <= *last_t_) {
    return InvalidArgumentError(what + ": non-monotonic timestamp: t_us " + std::to_string(frame.timestamp.us) +
                                " after " + std::to_string(last_t_->us));
  }
  if (frame.table && (!std::isfinite(frame.table->position_mm) || !std::isfinite(frame.table->height_mm))) {
    return InvalidArgumentError(what + ": table state is not finite");
  }
  std::string truth_line;
  if (info_.has_truth) {
    if (truth == nullptr) return InvalidArgumentError(what + ": the recording has truth but none was given");
    if (!truth->is_object()) return InvalidArgumentError(what + ": truth must be a JSON object, got " + truth->type_name());
    Json t = *truth;
    if (!t.contains("id")) {
      t["id"] = frame.id;
    } else if (!t["id"].is_number_integer() || t["id"].get<int64_t>() != frame.id) {
      return InvalidArgumentError(what + ": truth \"id\" is " + Dump(t["id"]) + ", expected the frame id " +
                                  std::to_string(frame.id));
    }
    truth_line = Dump(t);
  } else if (truth != nullptr) {
    return InvalidArgumentError(what + ": truth given but the recording was created with has_truth = false");
  }

  const std::string color_rel = ImageName("color", frame_count_);
  const std::string depth_rel = ImageName("depth", frame_count_);
  Status s = WritePng(partial_dir_ + "/" + color_rel, frame.color);
  if (!s.ok()) return Broken(s);
  if (frame.has_depth()) {
    s = WritePng(partial_dir_ + "/" + depth_rel, frame.depth);
    if (!s.ok()) return Broken(s);
  }
  OrderedJson line;
  line["id"] = frame.id;
  line["t_us"] = frame.timestamp.us;
  line["color"] = color_rel;
  line["depth"] = frame.has_depth() ? OrderedJson(depth_rel) : OrderedJson(nullptr);
  line["table"] = frame.table ? OrderedJson{{"position_mm", frame.table->position_mm},
                                            {"height_mm", frame.table->height_mm}}
                              : OrderedJson(nullptr);
  frames_out_ << Dump(line) << '\n';
  frames_out_.flush();
  if (!frames_out_) return Broken(DataLossError(partial_dir_ + "/frames.jsonl: write failed"));
  if (info_.has_truth) {
    truth_out_ << truth_line << '\n';
    truth_out_.flush();
    if (!truth_out_) return Broken(DataLossError(partial_dir_ + "/truth.jsonl: write failed"));
  }
  has_depth_ = has_depth_ || frame.has_depth();
  last_id_ = frame.id;
  last_t_ = frame.timestamp;
  ++frame_count_;
  return OkStatus();
}

Status RecordingWriter::Finish() {
  if (finished_) return FailedPreconditionError(dir_ + ": Finish() called twice");
  if (broken_) return FailedPreconditionError(dir_ + ": writer failed earlier; the recording is abandoned");
  frames_out_.close();
  if (frames_out_.fail()) return Broken(DataLossError(partial_dir_ + "/frames.jsonl: close failed"));
  if (info_.has_truth) {
    truth_out_.close();
    if (truth_out_.fail()) return Broken(DataLossError(partial_dir_ + "/truth.jsonl: close failed"));
  }
  OrderedJson meta;
  meta["format"] = kRecordingFormat;
  meta["version"] = kRecordingVersion;
  meta["camera"] = CameraToJson(info_.camera);
  meta["T_scanner_camera"] = TransformToJsonMm(info_.T_scanner_from_camera);
  meta["frame_count"] = frame_count_;
  meta["has_depth"] = has_depth_;
  meta["has_truth"] = info_.has_truth;
  meta["source"] = info_.source;
  meta["created_utc"] = created_utc_;
  meta["depth_unit"] = "mm";
  // One key per line, each value compact (the 4x4 transform reads as four rows).
  std::string text = "{\n";
  for (auto it = meta.begin(); it != meta.end(); ++it) {
    text += "  " + Dump(OrderedJson(it.key())) + ": ";
    if (it.key() == "T_scanner_camera") {
      text += "[\n";
      for (size_t r = 0; r < it.value().size(); ++r) text += "    " + Dump(it.value()[r]) + (r < 3 ? ",\n" : "\n");
      text += "  ]";
    } else {
      text += Dump(it.value());
    }
    text += std::next(it) == meta.end() ? "\n}\n" : ",\n";
  }
  Status s = WriteTextFileAtomic(partial_dir_ + "/recording.json", text);
  if (!s.ok()) return Broken(s);

  std::error_code ec;
  const std::string old_dir = dir_ + ".replaced";
  bool replaced = false;
  if (fs::exists(dir_, ec)) {
    if (!overwrite_) return Broken(AlreadyExistsError(dir_ + ": appeared while recording; not replacing it"));
    fs::remove_all(old_dir, ec);
    fs::rename(dir_, old_dir, ec);
    if (ec) return Broken(UnavailableError(dir_ + ": cannot move the old recording aside: " + ec.message()));
    replaced = true;
  }
  fs::rename(partial_dir_, dir_, ec);
  if (ec) {
    Status err = UnavailableError(partial_dir_ + ": cannot rename to " + dir_ + ": " + ec.message());
    if (replaced) fs::rename(old_dir, dir_, ec);  // put the old recording back
    return Broken(err);
  }
  finished_ = true;
  if (replaced) fs::remove_all(old_dir, ec);
  return OkStatus();
}

// ---------------------------------------------------------------------------------------------
// RecordingReader

StatusOr<std::unique_ptr<RecordingReader>> RecordingReader::Open(const std::string& dir_arg) {
  GPOS_ASSIGN_OR_RETURN(std::string dir, CleanDir(dir_arg));
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFoundError(dir + ": no such recording folder");
  const std::string path = dir + "/recording.json";
  if (!fs::exists(path, ec)) return NotFoundError(path + ": file not found (not a gpos recording folder?)");
  GPOS_ASSIGN_OR_RETURN(Json meta, ReadJsonFile(path));
  if (!meta.is_object()) return InvalidArgumentError(path + ": must be a JSON object");
  if (!meta.contains("format") || meta["format"] != kRecordingFormat) {
    return InvalidArgumentError(path + ": \"format\" must be \"" + kRecordingFormat + "\", got " +
                                (meta.contains("format") ? Dump(meta["format"]) : std::string("nothing")));
  }
  GPOS_ASSIGN_OR_RETURN(int64_t version, IntField(meta, "version", path));
  if (version != kRecordingVersion) {
    return InvalidArgumentError(path + ": unsupported version " + std::to_string(version) + " (this gpos reads version " +
                                std::to_string(kRecordingVersion) + ")");
  }
  std::unique_ptr<RecordingReader> r(new RecordingReader());
  r->dir_ = dir;
  if (!meta.contains("camera")) return InvalidArgumentError(path + ": missing key \"camera\"");
  GPOS_ASSIGN_OR_RETURN(r->info_.camera, CameraFromJson(meta["camera"], path + ": camera"));
  if (!meta.contains("T_scanner_camera")) return InvalidArgumentError(path + ": missing key \"T_scanner_camera\"");
  GPOS_ASSIGN_OR_RETURN(r->info_.T_scanner_from_camera,
                        TransformFromJsonMm(meta["T_scanner_camera"], path + ": T_scanner_camera"));
  GPOS_ASSIGN_OR_RETURN(int64_t frame_count, IntField(meta, "frame_count", path));
  if (frame_count < 0) return InvalidArgumentError(path + ": \"frame_count\" must be >= 0, got " + std::to_string(frame_count));
  GPOS_ASSIGN_OR_RETURN(r->has_depth_, BoolField(meta, "has_depth", path));
  GPOS_ASSIGN_OR_RETURN(r->info_.has_truth, BoolField(meta, "has_truth", path));
  if (meta.contains("depth_unit") && meta["depth_unit"] != "mm")
    return InvalidArgumentError(path + ": \"depth_unit\" must be \"mm\", got " + Dump(meta["depth_unit"]));
  if (meta.contains("source") && meta["source"].is_string()) r->info_.source = meta["source"].get<std::string>();
  if (meta.contains("created_utc") && meta["created_utc"].is_string())
    r->created_utc_ = meta["created_utc"].get<std::string>();

  GPOS_RETURN_IF_ERROR(r->LoadFrames());
  if (static_cast<int64_t>(r->entries_.size()) != frame_count) {
    return InvalidArgumentError(dir + "/frames.jsonl: has " + std::to_string(r->entries_.size()) + " frames but " +
                                path + " says frame_count " + std::to_string(frame_count));
  }
  GPOS_RETURN_IF_ERROR(r->LoadTruth());
  return r;
}

Status RecordingReader::LoadFrames() {
  const std::string path = dir_ + "/frames.jsonl";
  GPOS_ASSIGN_OR_RETURN(std::vector<TextLine> lines, ReadTextLines(path));
  bool any_depth = false;
  std::error_code ec;
  for (const TextLine& line : lines) {
    const std::string where = path + " line " + std::to_string(line.number);
    if (line.text.empty()) return InvalidArgumentError(where + ": empty line");
    Json j;
    try {
      j = Json::parse(line.text);
    } catch (const Json::exception& e) {
      return InvalidArgumentError(where + ": malformed JSON (" + e.what() + ")");
    }
    if (!j.is_object()) return InvalidArgumentError(where + ": must be a JSON object");
    Entry e;
    GPOS_ASSIGN_OR_RETURN(e.id, IntField(j, "id", where));
    GPOS_ASSIGN_OR_RETURN(e.t.us, IntField(j, "t_us", where));
    if (!entries_.empty()) {
      const Entry& prev = entries_.back();
      if (e.id <= prev.id) {
        return InvalidArgumentError(where + ": frame id " + std::to_string(e.id) + " is not greater than the previous id " +
                                    std::to_string(prev.id) + " (ids must strictly increase)");
      }
      if (e.t <= prev.t) {
        return InvalidArgumentError("non-monotonic timestamp at line " + std::to_string(line.number) + " of " + path +
                                    ": " + std::to_string(e.t.us) + " after " + std::to_string(prev.t.us));
      }
    }
    if (!j.contains("color") || !j["color"].is_string())
      return InvalidArgumentError(where + ": \"color\" must be a file name");
    const std::string color_rel = j["color"].get<std::string>();
    GPOS_RETURN_IF_ERROR(CheckRelative(color_rel, where));
    e.color_path = dir_ + "/" + color_rel;
    if (j.contains("depth") && !j["depth"].is_null()) {
      if (!j["depth"].is_string()) return InvalidArgumentError(where + ": \"depth\" must be a file name or null");
      const std::string depth_rel = j["depth"].get<std::string>();
      GPOS_RETURN_IF_ERROR(CheckRelative(depth_rel, where));
      if (!has_depth_) return InvalidArgumentError(where + ": has a depth image but recording.json says has_depth false");
      e.depth_path = dir_ + "/" + depth_rel;
      any_depth = true;
    }
    GPOS_ASSIGN_OR_RETURN(e.table, TableFromJson(j.contains("table") ? j["table"] : Json(nullptr), where));
    for (const std::string* p : {&e.color_path, &e.depth_path}) {
      if (!p->empty() && !fs::is_regular_file(*p, ec))
        return NotFoundError(*p + ": file not found (referenced by " + where + ")");
    }
    entries_.push_back(std::move(e));
  }
  if (has_depth_ && !any_depth && !entries_.empty())
    return InvalidArgumentError(path + ": no frame has depth but recording.json says has_depth true");
  return OkStatus();
}

Status RecordingReader::LoadTruth() {
  if (!info_.has_truth) return OkStatus();
  const std::string path = dir_ + "/truth.jsonl";
  std::error_code ec;
  if (!fs::exists(path, ec)) return NotFoundError(path + ": file not found (recording.json says has_truth true)");
  GPOS_ASSIGN_OR_RETURN(std::vector<TextLine> lines, ReadTextLines(path));
  if (lines.size() != entries_.size()) {
    return InvalidArgumentError(path + ": has " + std::to_string(lines.size()) + " lines but " + dir_ +
                                "/frames.jsonl has " + std::to_string(entries_.size()) + " frames");
  }
  for (size_t k = 0; k < lines.size(); ++k) {
    const std::string where = path + " line " + std::to_string(lines[k].number);
    Json j;
    try {
      j = Json::parse(lines[k].text);
    } catch (const Json::exception& e) {
      return InvalidArgumentError(where + ": malformed JSON (" + e.what() + ")");
    }
    if (!j.is_object()) return InvalidArgumentError(where + ": must be a JSON object");
    GPOS_ASSIGN_OR_RETURN(int64_t id, IntField(j, "id", where));
    if (id != entries_[k].id) {
      return InvalidArgumentError(where + ": \"id\" is " + std::to_string(id) + " but frames.jsonl has frame id " +
                                  std::to_string(entries_[k].id) + " on that line");
    }
    truth_.push_back(std::move(j));
  }
  return OkStatus();
}

StatusOr<Frame> RecordingReader::Read(size_t i) const {
  if (i >= entries_.size()) {
    return OutOfRangeError(dir_ + ": frame index " + std::to_string(i) + " out of range (recording has " +
                           std::to_string(entries_.size()) + " frames)");
  }
  const Entry& e = entries_[i];
  const PinholeCamera& cam = info_.camera;
  auto check_size = [&](const cv::Mat& m, const std::string& p) -> Status {
    if (m.cols == cam.width_px && m.rows == cam.height_px) return OkStatus();
    return InvalidArgumentError(p + ": image is " + SizeText(m.cols, m.rows) + " but the camera in " + dir_ +
                                "/recording.json is " + SizeText(cam.width_px, cam.height_px));
  };
  Frame f;
  f.id = e.id;
  f.timestamp = e.t;
  f.table = e.table;
  GPOS_ASSIGN_OR_RETURN(f.color, ReadPng(e.color_path));
  if (f.color.type() != CV_8UC3) {
    return InvalidArgumentError(e.color_path + ": colour must be CV_8UC3 (8-bit BGR), got " + MatTypeName(f.color.type()));
  }
  GPOS_RETURN_IF_ERROR(check_size(f.color, e.color_path));
  if (!e.depth_path.empty()) {
    GPOS_ASSIGN_OR_RETURN(f.depth, ReadPng(e.depth_path));
    if (f.depth.type() != CV_16UC1) {
      return InvalidArgumentError(e.depth_path + ": depth must be CV_16UC1 (millimetres), got " +
                                  MatTypeName(f.depth.type()));
    }
    GPOS_RETURN_IF_ERROR(check_size(f.depth, e.depth_path));
  }
  return f;
}

StatusOr<Json> RecordingReader::ReadTruth(size_t i) const {
  if (!info_.has_truth) return FailedPreconditionError(dir_ + ": recording has no truth.jsonl");
  if (i >= truth_.size()) {
    return OutOfRangeError(dir_ + "/truth.jsonl: index " + std::to_string(i) + " out of range (" +
                           std::to_string(truth_.size()) + " lines)");
  }
  return truth_[i];
}

}  // namespace gpos::io
