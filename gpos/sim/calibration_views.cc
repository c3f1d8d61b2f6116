// gpos/sim/calibration_views.cc
#include "gpos/sim/calibration_views.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "gpos/io/recording.h"

namespace gpos::sim {
namespace {

// The panel's eight box corners in the world for a table state.
std::vector<Vec3d> PanelCorners(const TablePanel& p, const TableState& t) {
  std::vector<Vec3d> out;
  const double w = p.image->extent_x_m, h = p.image->extent_y_m;
  for (int i = 0; i < 8; ++i)
    out.push_back(WorldFromTable(t) * p.table_from_panel *
                  Vec3d((i & 1) ? w : 0.0, (i & 2) ? h : 0.0, (i & 4) ? p.thickness_m : 0.0));
  return out;
}

Status ValidatePanel(const TablePanel& p) {
  if (!p.image || p.image->width <= 0 || p.image->height <= 0 ||
      p.image->texels.size() != static_cast<size_t>(p.image->width) * p.image->height ||
      !(p.image->extent_x_m > 0) || !(p.image->extent_y_m > 0))
    return InvalidArgumentError("calibration views: the panel needs an image with texels and a positive extent");
  if (!(p.thickness_m >= 0) || !p.table_from_panel.matrix().allFinite())
    return InvalidArgumentError("calibration views: the panel pose and thickness must be finite");
  return OkStatus();
}

}  // namespace

StatusOr<std::shared_ptr<const ImageTexture>> MakePanelTexture(const cv::Mat& image, double extent_x_m,
                                                               double extent_y_m, double blur_sigma_texels,
                                                               float black, float white) {
  if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_8UC3))
    return InvalidArgumentError("panel texture: the image must be CV_8UC1 or CV_8UC3");
  if (!(extent_x_m > 0) || !(extent_y_m > 0) || !std::isfinite(extent_x_m) || !std::isfinite(extent_y_m) ||
      !(blur_sigma_texels >= 0))
    return InvalidArgumentError("panel texture: the extent must be positive and the blur >= 0");
  cv::Mat bgr;
  if (image.channels() == 1) cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  else bgr = image;
  cv::Mat f;
  bgr.convertTo(f, CV_32FC3, 1.0 / 255.0);
  cv::pow(f, 2.2, f);  // sRGB-ish decode to linear
  if (blur_sigma_texels > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), blur_sigma_texels, blur_sigma_texels, cv::BORDER_REPLICATE);
  auto tex = std::make_shared<ImageTexture>();
  tex->width = f.cols;
  tex->height = f.rows;
  tex->extent_x_m = extent_x_m;
  tex->extent_y_m = extent_y_m;
  tex->texels.resize(static_cast<size_t>(f.cols) * f.rows);
  for (int r = 0; r < f.rows; ++r) {
    const cv::Vec3f* row = f.ptr<cv::Vec3f>(r);
    for (int c = 0; c < f.cols; ++c) {
      const cv::Vec3f& v = row[c];  // B G R
      tex->texels[static_cast<size_t>(r) * f.cols + c] =
          Vec3f(black + (white - black) * v[2], black + (white - black) * v[1], black + (white - black) * v[0]);
    }
  }
  return std::shared_ptr<const ImageTexture>(std::move(tex));
}

StatusOr<PanelViews> PlanPanelViews(const TablePanel& panel, const PanelViewsOptions& o) {
  GPOS_RETURN_IF_ERROR(ValidatePanel(panel));
  if (o.tables.empty() && (o.positions < 1 || o.positions > 200))
    return InvalidArgumentError("calibration views: --positions must be in [1, 200], got " +
                                std::to_string(o.positions));
  if (!(o.position_min_mm <= o.position_max_mm) || !(o.height_min_mm <= o.height_max_mm))
    return InvalidArgumentError("calibration views: the travel limits are inverted");
  DomainOptions d;
  d.lighting = "normal";
  d.gloves = "none";
  d.width_px = o.width_px;
  d.height_px = o.height_px;
  d.camera_height_m = o.camera_height_m;
  GPOS_RETURN_IF_ERROR(d.Validate());
  SceneIntent intent;
  intent.technicians = 0;
  Rng rng(o.seed);
  PanelViews plan;
  plan.spec = SampleScene(d, intent, rng);
  RoomSpec& r = plan.spec.room;
  r.empty_table = true;
  r.clutter.clear();
  r.panel = panel;
  r.color_sensor.jpeg_quality = 0;  // calibration frames are captured lossless (the recording's PNGs)
  const Isometry3d T_cam_world = r.T_scanner_from_camera.inverse();
  // Candidates on a 25 mm grid (whole millimetres, as a table reports them).
  std::vector<TableState> ok;
  const double step = 25.0;
  for (double z = std::ceil(o.position_min_mm / step) * step; z <= o.position_max_mm; z += step)
    for (double y = std::ceil(o.height_min_mm / step) * step; y <= o.height_max_mm; y += step) {
      TableState t{z, y};
      bool fits = true;
      for (const Vec3d& c : PanelCorners(panel, t)) {
        if (c.z() > r.gantry_face_z_m - 0.02) fits = false;  // in or at the bore: hidden by the gantry
        auto px = r.camera.Project(T_cam_world * c);
        if (!px || px->x() < o.margin_px || px->y() < o.margin_px || px->x() > r.camera.width_px - o.margin_px ||
            px->y() > r.camera.height_px - o.margin_px)
          fits = false;
        if (!fits) break;
      }
      if (fits) ok.push_back(t);
    }
  if (!o.tables.empty()) {
    plan.tables = o.tables;
    r.table = plan.tables[0];
    r.T_scanner_from_camera = o.camera_motion * r.T_scanner_from_camera;
    return plan;
  }
  if (static_cast<int>(ok.size()) < o.positions)
    return FailedPreconditionError("calibration views: only " + std::to_string(ok.size()) +
                                   " table states keep the whole panel in view (seed " + std::to_string(o.seed) +
                                   "), " + std::to_string(o.positions) + " asked for");
  // Farthest-point order, normalised by the travel, from a random start.
  const double sz = std::max(1.0, o.position_max_mm - o.position_min_mm),
               sy = std::max(1.0, o.height_max_mm - o.height_min_mm);
  std::vector<double> dist(ok.size(), std::numeric_limits<double>::infinity());
  size_t next = static_cast<size_t>(rng.UniformInt(0, static_cast<int>(ok.size()) - 1));
  for (int k = 0; k < o.positions; ++k) {
    plan.tables.push_back(ok[next]);
    size_t best = 0;
    double best_d = -1;
    for (size_t i = 0; i < ok.size(); ++i) {
      const double dz = (ok[i].position_mm - ok[next].position_mm) / sz,
                   dy = (ok[i].height_mm - ok[next].height_mm) / sy;
      dist[i] = std::min(dist[i], dz * dz + dy * dy);
      if (dist[i] > best_d) {
        best_d = dist[i];
        best = i;
      }
    }
    next = best;
  }
  r.table = plan.tables[0];
  r.T_scanner_from_camera = o.camera_motion * r.T_scanner_from_camera;
  return plan;
}

StatusOr<std::vector<SimFrame>> RenderPanelViews(const TablePanel& panel, const PanelViewsOptions& o,
                                                 PanelViews* plan_out) {
  GPOS_ASSIGN_OR_RETURN(PanelViews plan, PlanPanelViews(panel, o));
  std::vector<SimFrame> frames;
  Rng base(o.seed);
  for (size_t i = 0; i < plan.tables.size(); ++i) {
    SceneSpec s = plan.spec;
    s.room.table = plan.tables[i];
    Rng sensor = base.Fork(o.sensor_key + i);
    // One frame per second of "installer time"; ids from 0.
    frames.push_back(RenderSimFrame(s, static_cast<FrameId>(i), Timestamp{static_cast<int64_t>(i) * 1000000},
                                    sensor, o.threads));
  }
  if (plan_out) *plan_out = std::move(plan);
  return frames;
}

Status WritePanelRecording(const std::string& dir, const TablePanel& panel, const PanelViewsOptions& o,
                           bool overwrite, PanelViews* plan_out) {
  PanelViews plan;
  GPOS_ASSIGN_OR_RETURN(std::vector<SimFrame> frames, RenderPanelViews(panel, o, &plan));
  io::RecordingInfo info;
  info.camera = plan.spec.room.camera;
  info.T_scanner_from_camera = plan.spec.room.T_scanner_from_camera;
  info.source = "sim:calibration seed " + std::to_string(o.seed) + " positions " + std::to_string(o.positions);
  info.has_truth = true;
  GPOS_ASSIGN_OR_RETURN(auto writer, io::RecordingWriter::Create(dir, info, overwrite));
  for (size_t i = 0; i < frames.size(); ++i) {
    Json truth = frames[i].truth.ToJson();
    truth["T_scanner_camera_true"] = TransformToJsonMm(plan.spec.room.T_scanner_from_camera);
    truth["T_scanner_panel"] = TransformToJsonMm(WorldFromTable(plan.tables[i]) * panel.table_from_panel);
    GPOS_RETURN_IF_ERROR(writer->Append(frames[i].frame, &truth));
  }
  GPOS_RETURN_IF_ERROR(writer->Finish());
  if (plan_out) *plan_out = std::move(plan);
  return OkStatus();
}

StatusOr<std::unique_ptr<PanelFrameSource>> PanelFrameSource::Create(const TablePanel& panel,
                                                                      const PanelViewsOptions& o,
                                                                      const Clock* clock) {
  std::unique_ptr<PanelFrameSource> src(new PanelFrameSource());
  GPOS_ASSIGN_OR_RETURN(src->plan_, PlanPanelViews(panel, o));
  src->options_ = o;
  src->clock_ = clock;
  return src;
}

StatusOr<std::optional<Frame>> PanelFrameSource::Next() {
  const FrameId id = next_id_++;
  const Timestamp t = clock_ ? clock_->Now() : Timestamp{static_cast<int64_t>(id) * 1000000 / 30};
  Rng sensor = Rng(options_.seed).Fork(options_.sensor_key + id);
  SimFrame f = RenderSimFrame(plan_.spec, id, t, sensor, options_.threads);
  Json truth = f.truth.ToJson();
  truth["T_scanner_camera_true"] = TransformToJsonMm(plan_.spec.room.T_scanner_from_camera);
  truth["T_scanner_panel"] = TransformToJsonMm(WorldFromTable(plan_.spec.room.table) * plan_.spec.room.panel->table_from_panel);
  last_truth_ = std::move(truth);
  return std::optional<Frame>(std::move(f.frame));
}

std::string PanelFrameSource::description() const {
  return "sim:calibration seed " + std::to_string(options_.seed) + " (the board on the table, following the table)";
}

}  // namespace gpos::sim
