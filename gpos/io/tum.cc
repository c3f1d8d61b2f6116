// gpos/io/tum.cc: TUM RGB-D list parsing, associate.py-style matching and TumSource.
#include "gpos/io/tum.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <tuple>

#include "gpos/io/image_io.h"

namespace gpos::io {
namespace fs = std::filesystem;
namespace {

// "1305031102.175304" -> seconds (strtod, as Python's float()) and exact microseconds.
bool ParseTimestamp(const std::string& s, double* t_s, int64_t* t_us) {
  size_t dot = s.find('.');
  const std::string whole = s.substr(0, dot);
  const std::string frac = dot == std::string::npos ? "" : s.substr(dot + 1);
  auto all_digits = [](const std::string& d) {
    return std::all_of(d.begin(), d.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
  };
  if (whole.empty() || whole.size() > 12 || !all_digits(whole) || !all_digits(frac)) return false;
  if (dot != std::string::npos && frac.empty()) return false;
  int64_t us = std::stoll(whole) * 1000000;
  int64_t scale = 100000;  // µs per digit of the fraction
  for (size_t k = 0; k < 6 && k < frac.size(); ++k, scale /= 10) us += (frac[k] - '0') * scale;
  if (frac.size() > 6 && frac[6] >= '5') ++us;  // round half up at the 7th digit
  *t_us = us;
  *t_s = std::strtod(s.c_str(), nullptr);
  return true;
}

}  // namespace

PinholeCamera TumOptions::DefaultCamera() {
  PinholeCamera c;
  c.width_px = 640;
  c.height_px = 480;
  c.fx = 525.0;
  c.fy = 525.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

Status TumOptions::Validate() const {
  Status s = camera.Validate();
  if (!s.ok()) return s.WithContext("TumOptions.camera");
  if (!(max_difference_s > 0) || !std::isfinite(max_difference_s)) {
    return InvalidArgumentError("TumOptions.max_difference_s must be positive, got " + std::to_string(max_difference_s));
  }
  if (!(depth_units_per_m > 0) || !std::isfinite(depth_units_per_m)) {
    return InvalidArgumentError("TumOptions.depth_units_per_m must be positive, got " + std::to_string(depth_units_per_m));
  }
  return OkStatus();
}

StatusOr<std::vector<TumListEntry>> ReadTumList(const std::string& path) {
  GPOS_ASSIGN_OR_RETURN(std::vector<TextLine> lines, ReadTextLines(path));
  std::vector<TumListEntry> out;
  std::string prev_stamp;
  for (const TextLine& line : lines) {
    const size_t first = line.text.find_first_not_of(" \t");
    if (first == std::string::npos || line.text[first] == '#') continue;  // blank or comment
    std::istringstream fields(line.text);
    std::string stamp, file, extra;
    fields >> stamp >> file;
    const std::string where = path + " line " + std::to_string(line.number);
    if (file.empty() || (fields >> extra)) {
      return InvalidArgumentError(where + ": expected 'timestamp filename', got '" + line.text + "'");
    }
    TumListEntry e;
    if (!ParseTimestamp(stamp, &e.t_s, &e.t_us)) {
      return InvalidArgumentError(where + ": expected 'timestamp filename', but '" + stamp +
                                  "' is not a timestamp in seconds");
    }
    if (!out.empty() && e.t_us <= out.back().t_us) {
      return InvalidArgumentError(where + ": non-monotonic timestamp " + stamp + " after " + prev_stamp + " on line " +
                                  std::to_string(out.back().line) + " (timestamps must strictly increase)");
    }
    prev_stamp = stamp;
    e.file = file;
    e.line = line.number;
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<std::pair<size_t, size_t>> AssociateTimestamps(const std::vector<double>& a,
                                                           const std::vector<double>& b,
                                                           double max_difference_s) {
  // Candidate pairs (diff, i, j): sorting these tuples is associate.py's sort of (diff, a, b),
  // since index order is time order.
  std::vector<std::tuple<double, size_t, size_t>> candidates;
  for (size_t i = 0; i < a.size(); ++i) {
    // A window wider than needed; the exact test below is associate.py's.
    auto lo = std::lower_bound(b.begin(), b.end(), a[i] - 2 * max_difference_s);
    for (auto it = lo; it != b.end() && *it <= a[i] + 2 * max_difference_s; ++it) {
      const double diff = std::abs(a[i] - *it);
      if (diff < max_difference_s) candidates.emplace_back(diff, i, static_cast<size_t>(it - b.begin()));
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<bool> a_used(a.size(), false), b_used(b.size(), false);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const auto& [diff, i, j] : candidates) {
    if (a_used[i] || b_used[j]) continue;
    a_used[i] = b_used[j] = true;
    matches.emplace_back(i, j);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

StatusOr<std::unique_ptr<TumSource>> TumSource::Open(const std::string& dir_arg, const TumOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  fs::path p = fs::path(dir_arg).lexically_normal();
  if (!p.has_filename() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();
  const std::string dir = p.string();
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec)) return NotFoundError("'" + dir_arg + "': no such TUM sequence folder");
  for (const char* list : {"rgb.txt", "depth.txt"}) {
    if (!fs::is_regular_file(fs::path(dir) / list, ec))
      return NotFoundError(dir + "/" + list + ": file not found (not a TUM RGB-D sequence folder?)");
  }
  GPOS_ASSIGN_OR_RETURN(std::vector<TumListEntry> rgb, ReadTumList(dir + "/rgb.txt"));
  GPOS_ASSIGN_OR_RETURN(std::vector<TumListEntry> depth, ReadTumList(dir + "/depth.txt"));
  std::vector<double> rgb_t, depth_t;
  for (const auto& e : rgb) rgb_t.push_back(e.t_s);
  for (const auto& e : depth) depth_t.push_back(e.t_s);
  const auto matches = AssociateTimestamps(rgb_t, depth_t, options.max_difference_s);
  if (matches.empty()) {
    return InvalidArgumentError(dir + ": no rgb frame has a depth frame within " + std::to_string(options.max_difference_s) +
                                " s (" + std::to_string(rgb.size()) + " rgb, " + std::to_string(depth.size()) +
                                " depth timestamps)");
  }
  std::unique_ptr<TumSource> src(new TumSource());
  src->dir_ = dir;
  src->options_ = options;
  src->rgb_count_ = rgb.size();
  src->depth_count_ = depth.size();
  for (const auto& [i, j] : matches) {
    Pair pair{dir + "/" + rgb[i].file, dir + "/" + depth[j].file, rgb[i].t_us};
    if (!fs::is_regular_file(pair.color_path, ec))
      return NotFoundError(pair.color_path + ": file not found (listed in " + dir + "/rgb.txt line " +
                           std::to_string(rgb[i].line) + ")");
    if (!fs::is_regular_file(pair.depth_path, ec))
      return NotFoundError(pair.depth_path + ": file not found (listed in " + dir + "/depth.txt line " +
                           std::to_string(depth[j].line) + ")");
    src->pairs_.push_back(std::move(pair));
  }
  src->depth_lut_mm_.resize(65536);
  const double mm_per_unit = 1000.0 / options.depth_units_per_m;
  for (int v = 0; v < 65536; ++v) {
    const long mm = std::lround(v * mm_per_unit);
    src->depth_lut_mm_[v] = mm > 65535 ? 0 : static_cast<uint16_t>(mm);  // beyond 65.535 m: no reading
  }
  return src;
}

StatusOr<Frame> TumSource::Read(size_t i) const {
  if (i >= pairs_.size()) {
    return OutOfRangeError(dir_ + ": frame index " + std::to_string(i) + " out of range (" +
                           std::to_string(pairs_.size()) + " associated frames)");
  }
  const Pair& pair = pairs_[i];
  const PinholeCamera& cam = options_.camera;
  auto check_size = [&](const cv::Mat& m, const std::string& path) -> Status {
    if (m.cols == cam.width_px && m.rows == cam.height_px) return OkStatus();
    return InvalidArgumentError(path + ": image is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                                " but the TUM camera is " + std::to_string(cam.width_px) + "x" +
                                std::to_string(cam.height_px));
  };
  Frame f;
  f.id = static_cast<FrameId>(i);
  f.timestamp = Timestamp{pair.t_us - pairs_.front().t_us};
  GPOS_ASSIGN_OR_RETURN(f.color, ReadPng(pair.color_path));
  if (f.color.type() != CV_8UC3)
    return InvalidArgumentError(pair.color_path + ": colour must be CV_8UC3 (8-bit RGB), got " + MatTypeName(f.color.type()));
  GPOS_RETURN_IF_ERROR(check_size(f.color, pair.color_path));
  GPOS_ASSIGN_OR_RETURN(cv::Mat raw, ReadPng(pair.depth_path));
  if (raw.type() != CV_16UC1) {
    return InvalidArgumentError(pair.depth_path + ": TUM depth must be CV_16UC1 (" +
                                std::to_string(static_cast<int>(options_.depth_units_per_m)) + " units per metre), got " +
                                MatTypeName(raw.type()));
  }
  GPOS_RETURN_IF_ERROR(check_size(raw, pair.depth_path));
  f.depth.create(raw.size(), CV_16UC1);
  for (int r = 0; r < raw.rows; ++r) {
    const uint16_t* in = raw.ptr<uint16_t>(r);
    uint16_t* out = f.depth.ptr<uint16_t>(r);
    for (int c = 0; c < raw.cols; ++c) out[c] = depth_lut_mm_[in[c]];
  }
  return f;
}

StatusOr<std::optional<Frame>> TumSource::Next() {
  if (next_ >= pairs_.size()) return std::optional<Frame>();
  GPOS_ASSIGN_OR_RETURN(Frame f, Read(next_));
  ++next_;
  return std::optional<Frame>(std::move(f));
}

std::string TumSource::description() const {
  return "tum:" + dir_ + " (" + std::to_string(pairs_.size()) + " frames associated from " +
         std::to_string(rgb_count_) + " rgb and " + std::to_string(depth_count_) + " depth)";
}

}  // namespace gpos::io
