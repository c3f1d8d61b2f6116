// gpos/calib/depth_reference.cc
#include "gpos/calib/depth_reference.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace gpos::calib {
namespace {

std::string Pct(double f, int digits = 1) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.*f", digits, 100.0 * f);
  return b;
}

std::string Fixed3(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.3f", v);
  return b;
}

// Median of the valid pixels of cell (cx, cy), or 0 when fewer than min_fraction are valid.
// `buf` is scratch.
// step > 1: every step-th pixel in x and y only (from the cell's corner).
uint16_t CellDepth(const cv::Mat& d, int cell, int cx, int cy, double min_fraction, std::vector<uint16_t>& buf,
                   int step = 1) {
  const int x0 = cx * cell, y0 = cy * cell, x1 = std::min(d.cols, x0 + cell), y1 = std::min(d.rows, y0 + cell);
  buf.clear();
  int total = 0;
  for (int y = y0; y < y1; y += step) {
    const uint16_t* row = d.ptr<uint16_t>(y);
    for (int x = x0; x < x1; x += step, ++total)
      if (row[x]) buf.push_back(row[x]);
  }
  if (buf.empty() || static_cast<double>(buf.size()) < min_fraction * total) return 0;
  // The median (the mean of the two middle values for an even count, so that cells read from
  // fewer pixels at run time are not biased against the reference's).
  auto mid = buf.begin() + static_cast<std::ptrdiff_t>(buf.size() / 2);
  std::nth_element(buf.begin(), mid, buf.end());
  if (buf.size() % 2) return *mid;
  const uint16_t lower = *std::max_element(buf.begin(), mid);
  return static_cast<uint16_t>((static_cast<int>(lower) + *mid + 1) / 2);
}

Status CheckDepthImage(const cv::Mat& d, const std::string& what) {
  if (d.empty()) return InvalidArgumentError(what + ": the depth image is empty");
  if (d.type() != CV_16UC1) return InvalidArgumentError(what + ": the depth image must be CV_16UC1 (mm)");
  return OkStatus();
}

}  // namespace

Status DepthReferenceOptions::Validate() const {
  if (cell_px < 2 || cell_px > 64) return InvalidArgumentError("depth reference: cell_px must be in [2, 64], got " + std::to_string(cell_px));
  if (sample_step < 1 || sample_step > cell_px)
    return InvalidArgumentError("depth reference: sample_step must be in [1, cell_px], got " + std::to_string(sample_step));
  if (!(min_valid_fraction > 0 && min_valid_fraction <= 1))
    return InvalidArgumentError("depth reference: min_valid_fraction must be in (0, 1]");
  if (!(static_tol_mm >= 0) || !(static_tol_rel >= 0) || !std::isfinite(static_tol_mm) || !std::isfinite(static_tol_rel))
    return InvalidArgumentError("depth reference: the static tolerances must be finite and >= 0");
  return OkStatus();
}

Status DepthScaleOptions::Validate() const {
  if (!(min_valid_fraction > 0 && min_valid_fraction <= 1))
    return InvalidArgumentError("depth scale: min_valid_fraction must be in (0, 1]");
  if (min_cells < 1) return InvalidArgumentError("depth scale: min_cells must be >= 1");
  if (!(mode_halfwidth > 0 && mode_halfwidth < 0.1)) return InvalidArgumentError("depth scale: mode_halfwidth must be in (0, 0.1)");
  if (!(min_support > 0 && min_support <= 1)) return InvalidArgumentError("depth scale: min_support must be in (0, 1]");
  if (!(max_scale_error > 0 && max_scale_error < 0.5)) return InvalidArgumentError("depth scale: max_scale_error must be in (0, 0.5)");
  if (fault_frames < 1 || verify_frames < 1) return InvalidArgumentError("depth scale: fault_frames and verify_frames must be >= 1");
  return OkStatus();
}

int DepthReference::static_cells() const {
  return static_cast<int>(std::count_if(mm.begin(), mm.end(), [](uint16_t v) { return v != 0; }));
}

Json DepthReference::ToJson() const {
  // One string per row of cells ("2481 2483 0 ..."), so that the file stays readable: a JSON array
  // of 4800 numbers would be 4800 lines once indented.
  Json rows_j = Json::array();
  for (int y = 0; y < rows; ++y) {
    std::string line;
    for (int x = 0; x < cols; ++x) {
      if (x) line += ' ';
      line += std::to_string(mm[static_cast<size_t>(y) * cols + x]);
    }
    rows_j.push_back(line);
  }
  return Json{{"width_px", width_px}, {"height_px", height_px}, {"cell_px", cell_px}, {"sample_step", sample_step}, {"cols", cols},
              {"rows", rows},         {"views", views},         {"static_cells", static_cells()}, {"mm_rows", rows_j}};
}

StatusOr<DepthReference> DepthReferenceFromJson(const Json& j, const std::string& what) {
  const std::string w = what + ": \"depth_reference\"";
  if (!j.is_object()) return InvalidArgumentError(w + ": must be an object, got " + j.type_name());
  DepthReference r;
  struct IntKey {
    const char* key;
    int* out;
    int lo, hi;
  };
  for (const IntKey& k : {IntKey{"width_px", &r.width_px, 1, 100000}, IntKey{"height_px", &r.height_px, 1, 100000},
                          IntKey{"cell_px", &r.cell_px, 2, 64}, IntKey{"sample_step", &r.sample_step, 1, 64},
                          IntKey{"cols", &r.cols, 1, 100000},
                          IntKey{"rows", &r.rows, 1, 100000}, IntKey{"views", &r.views, 2, 100000}}) {
    if (!j.contains(k.key)) return InvalidArgumentError(w + ": missing key \"" + k.key + "\"");
    if (!j[k.key].is_number_integer()) return InvalidArgumentError(w + ": \"" + k.key + "\" must be an integer");
    const int64_t v = j[k.key].get<int64_t>();
    if (v < k.lo || v > k.hi)
      return InvalidArgumentError(w + ": \"" + k.key + "\" must be in [" + std::to_string(k.lo) + ", " +
                                  std::to_string(k.hi) + "], got " + std::to_string(v));
    *k.out = static_cast<int>(v);
  }
  if (r.sample_step > r.cell_px)
    return InvalidArgumentError(w + ": \"sample_step\" " + std::to_string(r.sample_step) + " > \"cell_px\" " +
                                std::to_string(r.cell_px));
  if (r.cols != (r.width_px + r.cell_px - 1) / r.cell_px || r.rows != (r.height_px + r.cell_px - 1) / r.cell_px)
    return InvalidArgumentError(w + ": cols x rows " + std::to_string(r.cols) + "x" + std::to_string(r.rows) +
                                " do not tile a " + std::to_string(r.width_px) + "x" + std::to_string(r.height_px) +
                                " image in cells of " + std::to_string(r.cell_px) + " px");
  if (!j.contains("mm_rows") || !j["mm_rows"].is_array())
    return InvalidArgumentError(w + ": \"mm_rows\" must be an array of strings");
  const Json& a = j["mm_rows"];
  if (a.size() != static_cast<size_t>(r.rows))
    return InvalidArgumentError(w + ": \"mm_rows\" has " + std::to_string(a.size()) + " rows, \"rows\" is " +
                                std::to_string(r.rows));
  r.mm.reserve(static_cast<size_t>(r.cols) * r.rows);
  for (size_t y = 0; y < a.size(); ++y) {
    const std::string where = w + ": \"mm_rows\"[" + std::to_string(y) + "]";
    if (!a[y].is_string()) return InvalidArgumentError(where + " must be a string of integers");
    std::istringstream in(a[y].get<std::string>());
    int count = 0;
    for (std::string tok; in >> tok; ++count) {
      if (tok.size() > 5 || tok.find_first_not_of("0123456789") != std::string::npos || std::stol(tok) > 65535)
        return InvalidArgumentError(where + ": '" + tok.substr(0, 16) + "' is not an integer in [0, 65535] (mm)");
      r.mm.push_back(static_cast<uint16_t>(std::stol(tok)));
    }
    if (count != r.cols)
      return InvalidArgumentError(where + " has " + std::to_string(count) + " values, \"cols\" is " + std::to_string(r.cols));
  }
  if (j.contains("static_cells") && (!j["static_cells"].is_number_integer() ||
                                     j["static_cells"].get<int64_t>() != r.static_cells()))
    return InvalidArgumentError(w + ": \"static_cells\" does not match the non-zero count of \"mm\" (" +
                                std::to_string(r.static_cells()) + ")");
  if (r.static_cells() == 0) return InvalidArgumentError(w + ": no static (room) cell");
  return r;
}

StatusOr<DepthReference> BuildDepthReference(const std::vector<cv::Mat>& views, const DepthReferenceOptions& o) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  if (views.size() < 2)
    return InvalidArgumentError("depth reference: needs at least 2 views of the room (the table moved between them), got " +
                                std::to_string(views.size()));
  for (size_t i = 0; i < views.size(); ++i) {
    GPOS_RETURN_IF_ERROR(CheckDepthImage(views[i], "depth reference: view " + std::to_string(i)));
    if (views[i].size() != views[0].size())
      return InvalidArgumentError("depth reference: view " + std::to_string(i) + " is " + std::to_string(views[i].cols) +
                                  "x" + std::to_string(views[i].rows) + ", view 0 is " + std::to_string(views[0].cols) +
                                  "x" + std::to_string(views[0].rows));
  }
  DepthReference r;
  r.width_px = views[0].cols;
  r.height_px = views[0].rows;
  r.cell_px = o.cell_px;
  r.sample_step = o.sample_step;
  r.cols = (r.width_px + o.cell_px - 1) / o.cell_px;
  r.rows = (r.height_px + o.cell_px - 1) / o.cell_px;
  r.views = static_cast<int>(views.size());
  r.mm.assign(static_cast<size_t>(r.cols) * r.rows, 0);
  std::vector<uint16_t> buf, per_view(views.size());
  for (int cy = 0; cy < r.rows; ++cy)
    for (int cx = 0; cx < r.cols; ++cx) {
      bool all = true;
      for (size_t v = 0; v < views.size() && all; ++v) {
        per_view[v] = CellDepth(views[v], o.cell_px, cx, cy, o.min_valid_fraction, buf, o.sample_step);
        all = per_view[v] != 0;
      }
      if (!all) continue;
      std::vector<uint16_t> s = per_view;
      std::sort(s.begin(), s.end());
      const double med = s.size() % 2 ? s[s.size() / 2] : 0.5 * (s[s.size() / 2 - 1] + s[s.size() / 2]);
      const double tol = std::max(o.static_tol_mm, o.static_tol_rel * med);
      if (s.back() - s.front() > tol) continue;  // something moved here: the table, the board
      r.mm[static_cast<size_t>(cy) * r.cols + cx] = static_cast<uint16_t>(std::lround(med));
    }
  if (r.static_cells() == 0)
    return FailedPreconditionError("depth reference: no cell of the " + std::to_string(views.size()) +
                                   " views stays the same (no room visible, or the depth changes everywhere)");
  return r;
}

Json DepthScaleEstimate::ToJson() const {
  return Json{{"valid", valid}, {"ok", ok}, {"scale", scale}, {"support", support}, {"n_cells", n_cells}, {"reason", reason}};
}

uint16_t RoomCellDepth(const cv::Mat& depth_mm, const DepthReference& ref, int cx, int cy, double min_valid_fraction,
                       std::vector<uint16_t>& buf) {
  return CellDepth(depth_mm, ref.cell_px, cx, cy, min_valid_fraction, buf, ref.sample_step);
}

DepthScaleEstimate EstimateDepthScale(const cv::Mat& d, const DepthReference& ref, const DepthScaleOptions& o) {
  DepthScaleEstimate e;
  if (Status s = o.Validate(); !s.ok()) {
    e.reason = s.message();
    return e;
  }
  if (Status s = CheckDepthImage(d, "depth scale"); !s.ok()) {
    e.reason = "depth scale unverified: " + s.message();
    return e;
  }
  if (d.cols != ref.width_px || d.rows != ref.height_px) {
    e.reason = "depth scale unverified: the depth image is " + std::to_string(d.cols) + "x" + std::to_string(d.rows) +
               ", the reference " + std::to_string(ref.width_px) + "x" + std::to_string(ref.height_px);
    return e;
  }
  std::vector<double> ratio;
  ratio.reserve(ref.mm.size());
  std::vector<uint16_t> buf;
  for (int cy = 0; cy < ref.rows; ++cy)
    for (int cx = 0; cx < ref.cols; ++cx) {
      const uint16_t rm = ref.mm[static_cast<size_t>(cy) * ref.cols + cx];
      if (!rm) continue;
      const uint16_t m = CellDepth(d, ref.cell_px, cx, cy, o.min_valid_fraction, buf, ref.sample_step);
      if (m) ratio.push_back(static_cast<double>(m) / rm);
    }
  e.n_cells = static_cast<int>(ratio.size());
  if (e.n_cells < o.min_cells) {
    e.reason = "depth scale unverified: " + std::to_string(e.n_cells) + " room cells visible < " + std::to_string(o.min_cells);
    return e;
  }
  std::sort(ratio.begin(), ratio.end());
  // The densest window [r_i, r_i + 2h] (two pointers); ties: the first.
  const double w = 2 * o.mode_halfwidth;
  size_t best_i = 0, best_n = 0;
  for (size_t i = 0, j = 0; i < ratio.size(); ++i) {
    if (j < i) j = i;
    while (j < ratio.size() && ratio[j] <= ratio[i] + w) ++j;
    if (j - i > best_n) {
      best_n = j - i;
      best_i = i;
    }
  }
  e.scale = ratio[best_i + best_n / 2];
  e.support = static_cast<double>(best_n) / ratio.size();
  if (e.support < o.min_support) {
    e.reason = "depth scale unverified: only " + Pct(e.support, 0) + " % of " + std::to_string(e.n_cells) +
               " room cells agree on a scale (< " + Pct(o.min_support, 0) + " %)";
    return e;
  }
  e.valid = true;
  const double err = e.scale - 1.0;
  if (std::fabs(err) > o.max_scale_error) {
    e.reason = "depth scale " + Fixed3(e.scale) + " against the room (" + std::to_string(e.n_cells) + " cells, " +
               Pct(e.support, 0) + " % agree): |error| " + Pct(std::fabs(err)) + " % > " + Pct(o.max_scale_error) + " %";
    return e;
  }
  e.ok = true;
  return e;
}

StatusOr<DepthScaleMonitor> DepthScaleMonitor::Create(DepthReference ref, const DepthScaleOptions& o) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  if (ref.static_cells() == 0 || ref.mm.size() != static_cast<size_t>(ref.cols) * ref.rows)
    return InvalidArgumentError("depth scale monitor: the reference has no static cells");
  return DepthScaleMonitor(std::move(ref), o);
}

DepthScaleVerdict DepthScaleMonitor::OnFrame(const cv::Mat& depth_mm) {
  DepthScaleVerdict v;
  v.estimate = EstimateDepthScale(depth_mm, ref_, o_);
  if (v.estimate.ok)
    check_.Good();
  else
    check_.Bad(v.estimate.reason);
  v.healthy = check_.healthy();
  if (!v.healthy) {
    if (!v.estimate.ok) v.reason = v.estimate.reason;
    else if (!check_.verified_once())
      v.reason = "depth scale not yet verified (" + std::to_string(check_.good_run()) + " of " +
                 std::to_string(o_.verify_frames) + " checks)";
    else
      v.reason = check_.Recovering("good checks");
  }
  last_ = v;
  return v;
}

}  // namespace gpos::calib
