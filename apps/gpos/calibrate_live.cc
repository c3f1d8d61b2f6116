// apps/gpos/calibrate_live.cc
#include "apps/gpos/calibrate_live.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

#include "apps/gpos/motion_link.h"
#include "gpos/core/parse.h"
#include "gpos/core/time.h"
#include "gpos/io/frame_source.h"
#include "gpos/io/recording.h"
#include "gpos/workflow/audit_log.h"

namespace gpos::cli {

namespace {

constexpr double kTickS = 0.05;            // the gate's tick (>= 20 Hz, SAFETY 2)
constexpr double kStillMm = 0.1;           // the table must not move more while a frame is taken
constexpr char kTwinPrefix[] = "sim:calibration";
// Where the twin's simulated table starts (and the state the twin's room is planned with).
constexpr TableState kTwinStart{-900.0, -170.0};

std::atomic<bool> g_interrupted{false};
void OnInterrupt(int) { g_interrupted.store(true); }

std::string Mm(double v) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(1) << v;
  return os.str();
}

std::string StateString(const TableState& t) { return Mm(t.position_mm) + " / " + Mm(t.height_mm) + " mm"; }

// "sim:calibration?seed=2&camera_shift_mm=3,0,0&resolution=1280x960" -> options of the twin.
StatusOr<sim::PanelViewsOptions> ParseTwinSource(const std::string& spec) {
  sim::PanelViewsOptions o;
  o.width_px = 1280;
  o.height_px = 960;  // as gpos simulate calibration
  o.threads = 2;
  o.positions = 1;
  std::string rest = spec.substr(std::string(kTwinPrefix).size());
  if (rest.empty()) return o;
  const std::string usage = "expected sim:calibration[?seed=S][&camera_shift_mm=X,Y,Z][&resolution=WxH]";
  if (rest[0] != '?') return InvalidArgumentError("--source '" + spec + "': " + usage);
  std::stringstream ss(rest.substr(1));
  std::string kv;
  while (std::getline(ss, kv, '&')) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos) return InvalidArgumentError("--source '" + spec + "': '" + kv + "' is not KEY=VALUE (" + usage + ")");
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (k == "seed") {
      char* end = nullptr;
      const unsigned long long s = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end != 0 || v[0] == '-') return InvalidArgumentError("--source '" + spec + "': seed '" + v + "' is not a whole number >= 0");
      o.seed = s;
    } else if (k == "camera_shift_mm") {
      const auto t = ParseFiniteTriple(v);
      if (!t) return InvalidArgumentError("--source '" + spec + "': camera_shift_mm '" + v + "' is not X,Y,Z (mm)");
      o.camera_motion.translation() = Vec3d((*t)[0], (*t)[1], (*t)[2]) * 1e-3;
    } else if (k == "resolution") {
      GPOS_ASSIGN_OR_RETURN(auto wh, sim::ParseResolution(v));
      o.width_px = wh.first;
      o.height_px = wh.second;
    } else {
      return InvalidArgumentError("--source '" + spec + "': unknown key '" + k + "' (" + usage + ")");
    }
  }
  return o;
}

}  // namespace

StatusOr<sim::TablePanel> BoardPanel(const calib::BoardSpec& board, double texels_per_mm, double print_blur_mm) {
  GPOS_RETURN_IF_ERROR(board.Validate());
  GPOS_ASSIGN_OR_RETURN(cv::Mat img, calib::DrawBoard(board, texels_per_mm));
  GPOS_ASSIGN_OR_RETURN(auto tex, sim::MakePanelTexture(img, board.width_mm() * 1e-3, board.height_mm() * 1e-3,
                                                        print_blur_mm * texels_per_mm));
  sim::TablePanel panel;
  panel.image = tex;
  panel.table_from_panel = board.T_table_board();
  panel.thickness_m = board.thickness_mm * 1e-3;
  return panel;
}

StatusOr<std::vector<TableState>> ParseTableStates(const std::string& list, const std::string& option) {
  std::vector<TableState> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    double p = 0, h = 0;
    char colon = 0, extra = 0;
    std::stringstream is(item);
    if (!(is >> p >> colon >> h) || colon != ':' || (is >> extra) || !std::isfinite(p) || !std::isfinite(h))
      return InvalidArgumentError(option + ": '" + item + "' is not POSITION:HEIGHT (mm), e.g. -600:-300");
    out.push_back(TableState{p, h});
  }
  if (out.empty()) return InvalidArgumentError(option + ": no table states given (POSITION:HEIGHT,... mm)");
  return out;
}

Status LiveViewsOptions::Validate() const {
  if (table.empty()) return InvalidArgumentError("calibrate: --table (sim or modbus://HOST:PORT) is required");
  if (source.empty()) return InvalidArgumentError("calibrate --table: --source is required (a camera, or sim:calibration)");
  const bool twin = source.rfind(kTwinPrefix, 0) == 0;
  if (!twin && table == "sim")
    return InvalidArgumentError("calibrate: --table sim moves a simulated table that only the twin's camera sees: use "
                                "--source sim:calibration[?seed=S], or a real table (modbus://HOST:PORT)");
  if (!(settle_s >= 0 && settle_s <= 10)) return InvalidArgumentError("calibrate: --settle-s must be in [0, 10] s");
  if (installer.empty()) return InvalidArgumentError("calibrate: --installer must name who moves the table");
  if (auto_tables && !tables.empty()) return InvalidArgumentError("calibrate: --tables is either auto or a list, not both");
  if (auto_tables && (auto_positions < 2 || auto_positions > 20))
    return InvalidArgumentError("calibrate: --tables auto needs 2..20 positions");
  if (audit_path.empty()) return InvalidArgumentError("calibrate: no audit log path");
  if (views_dir.empty()) return InvalidArgumentError("calibrate --table: --views DIR (where the views are written) is required");
  for (const TableState& t : tables)
    if (!std::isfinite(t.position_mm) || !std::isfinite(t.height_mm))
      return InvalidArgumentError("calibrate: --tables: every table state must be finite");
  return OkStatus();
}

StatusOr<LiveViewsResult> CaptureLiveViews(const LiveViewsOptions& o) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  const bool twin_source = o.source.rfind(kTwinPrefix, 0) == 0;
  ManualClock virtual_clock;
  SteadyClock steady;
  // Virtual time only where the table is this process's own simulation; a table behind a link (a
  // real one, or gpos table-sim) runs on the steady clock, and so does the twin that watches it.
  const bool virtual_time = twin_source && o.table == "sim";
  const Clock* clock = virtual_time ? static_cast<const Clock*>(&virtual_clock) : &steady;

  // The camera.
  std::unique_ptr<io::FrameSource> src;
  sim::PanelFrameSource* twin = nullptr;
  if (twin_source) {
    GPOS_ASSIGN_OR_RETURN(sim::PanelViewsOptions po, ParseTwinSource(o.source));
    GPOS_ASSIGN_OR_RETURN(sim::TablePanel panel, BoardPanel(o.board));
    // The room's planned first view only fixes the room; the table is the simulated table's.
    po.tables = {kTwinStart};
    GPOS_ASSIGN_OR_RETURN(auto p, sim::PanelFrameSource::Create(panel, po, clock));
    twin = p.get();
    src = std::move(p);
  } else {
    GPOS_ASSIGN_OR_RETURN(src, io::OpenFrameSource(o.source));
  }
  if (!src->has_depth())
    std::cout << "note: " << src->description() << " has no depth: the calibration gets no depth reference\n";

  // The table, through the gate.
  MotionLinkOptions lo;
  lo.table = o.table;
  if (!o.mac_key.empty()) lo.mac_key = o.mac_key;
  if (twin && o.table == "sim") {
    const sim::RoomSpec& room = twin->plan().spec.room;
    lo.sim_initial = kTwinStart;
    lo.sim_model.bore_face_mm = room.gantry_face_z_m * 1e3;
    lo.sim_model.longitudinal_min_mm = std::min(lo.sim_model.longitudinal_min_mm, -1500.0);
  }
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<MotionLink> link, MotionLink::Open(lo, clock));
  LiveViewsResult res;
  res.table_description = link->description();
  res.source_description = src->description();
  if (twin) res.twin_truth = *twin->T_scanner_from_camera();
  std::cout << "table: " << link->description() << (virtual_time ? " (virtual time, shared with the twin)" : "") << "\n"
            << "camera: " << src->description() << "\n";

  workflow::AuditHeader h;
  h.software = "gpos calibrate";
  h.calibration = Json{{"calibrating", true}, {"views", o.views_dir}};
  h.config = Json{{"table", link->description()}, {"source", src->description()}, {"installer", o.installer},
                  {"settle_s", o.settle_s}};
  GPOS_ASSIGN_OR_RETURN(auto audit, workflow::AuditLog::Open(o.audit_path, clock->Now(), h));
  control::MotionGate& gate = link->gate();
  control::GateInputs in;
  in.audit_ok = true;
  in.reason = "calibrating: no calibration yet";
  gate.SetInputs(in);

  auto drain = [&] {
    for (const control::GateEvent& e : gate.TakeEvents()) {
      std::ostringstream t;
      t << std::fixed << std::setprecision(2) << e.t.seconds();
      std::cout << "  gate " << control::GateEventKindName(e.kind) << " at " << t.str() << " s: " << e.detail << "\n";
      GPOS_RETURN_IF_ERROR(audit->Append("gate", e.t, Json{{"kind", control::GateEventKindName(e.kind)}, {"detail", e.detail}}));
    }
    return audit->status();
  };
  // One gate tick, 50 ms after the last (virtual: the clock moves; steady: a sleep).
  Timestamp next_tick = clock->Now();
  auto tick = [&]() -> StatusOr<control::TickResult> {
    next_tick = Timestamp{next_tick.us + static_cast<int64_t>(kTickS * 1e6)};
    if (virtual_time) {
      virtual_clock.Set(next_tick);
    } else {
      const int64_t wait_us = next_tick.us - steady.Now().us;
      if (wait_us > 0) std::this_thread::sleep_for(std::chrono::microseconds(wait_us));
    }
    const Timestamp now = clock->Now();
    if (g_interrupted.load()) {
      gate.Stop(now, control::GateStopCause::kOperatorStop, "Ctrl-C during calibration");
      GPOS_RETURN_IF_ERROR(drain());
      return FailedPreconditionError("calibrate: stopped by the operator (Ctrl-C); nothing written, nothing moves again");
    }
    control::TickResult r = gate.Tick(now);
    if (twin && gate.last_status()) twin->SetTable(gate.last_status()->position());
    GPOS_RETURN_IF_ERROR(drain());
    return r;
  };

  g_interrupted.store(false);
  auto old_int = std::signal(SIGINT, OnInterrupt);
  struct Restore {
    void (*h)(int);
    ~Restore() { std::signal(SIGINT, h); }
  } restore{old_int};

  GPOS_ASSIGN_OR_RETURN(control::TickResult first, tick());  // first heartbeat and status
  (void)first;
  if (!gate.last_status())
    return UnavailableError("calibrate: the table (" + link->description() + ") does not answer a status read");

  io::RecordingInfo info;
  info.camera = src->camera();
  info.T_scanner_from_camera = src->T_scanner_from_camera().value_or(Isometry3d::Identity());
  info.source = src->description() + "; table states read from " + link->description() + " (gpos calibrate --table)";
  info.has_truth = src->has_truth();
  GPOS_ASSIGN_OR_RETURN(auto writer, io::RecordingWriter::Create(o.views_dir, info, o.overwrite));

  std::vector<std::optional<TableState>> plan;
  for (const TableState& t : o.tables) plan.push_back(t);
  if (o.auto_tables) {
    const control::TableLimits& l = gate.last_status()->limits;
    const double m = 25.0;
    if (!(l.longitudinal_max_mm - l.longitudinal_min_mm > 2 * m) || !(l.height_max_mm - l.height_min_mm > 2 * m))
      return FailedPreconditionError("calibrate --tables auto: the table reports no usable travel (" +
                                     gate.last_status()->ToString() + ")");
    const int n = o.auto_positions;
    for (int i = 0; i < n; ++i) {
      const double p = l.longitudinal_min_mm + m + (l.longitudinal_max_mm - l.longitudinal_min_mm - 2 * m) * i / (n - 1);
      const double lo = l.height_min_mm + m, hi = l.height_max_mm - m;
      plan.push_back(TableState{std::round(p), i % 2 ? hi : lo});
      plan.push_back(TableState{std::round(p), i % 2 ? lo : hi});
    }
    std::cout << "tables auto: " << plan.size() << " states over the reported travel [" << l.longitudinal_min_mm << ", "
              << l.longitudinal_max_mm << "] x [" << l.height_min_mm << ", " << l.height_max_mm << "] mm\n";
  }
  if (plan.empty()) plan.push_back(std::nullopt);  // one view where the table is
  const int n = static_cast<int>(plan.size());
  for (int i = 0; i < n; ++i) {
    if (plan[i]) {
      const Timestamp t0 = clock->Now();
      std::cout << "view " << (i + 1) << "/" << n << ": moving the table to " << StateString(*plan[i]) << "\n";
      Status s = gate.StartCalibrationMove(t0, *plan[i], o.installer);
      GPOS_RETURN_IF_ERROR(drain());
      if (!s.ok()) return s.WithContext("calibrate: the move to " + StateString(*plan[i]) + " was refused; nothing written");
      ++res.moves;
      for (;;) {
        GPOS_ASSIGN_OR_RETURN(control::TickResult r, tick());
        if (r.stopped)
          return FailedPreconditionError("calibrate: the table was stopped on its way to " + StateString(*plan[i]) + " (" +
                              control::GateStopCauseName(r.cause) + ": " + r.detail +
                              "); nothing written, nothing moves again until a reset");
        if (r.arrived) break;
        if (r.state != control::GateState::kMoving)
          return FailedPreconditionError("calibrate: the gate left the motion to " + StateString(*plan[i]) + " without arriving");
      }
      res.motion_s += SecondsBetween(t0, clock->Now());
    } else {
      std::cout << "view 1/1: the table stays where it is\n";
    }
    // Settle at standstill, then one frame between two status reads that agree.
    const Timestamp settle_end = Timestamp{clock->Now().us + static_cast<int64_t>(o.settle_s * 1e6)};
    while (clock->Now() < settle_end) GPOS_RETURN_IF_ERROR(tick().status());
    GPOS_RETURN_IF_ERROR(tick().status());
    if (!gate.last_status()) return UnavailableError("calibrate: no table status before the capture");
    const control::TableStatus before = *gate.last_status();
    if (!before.AtStandstill() || before.state != control::TableMotionState::kIdle)
      return FailedPreconditionError("calibrate: the table is not at standstill for view " + std::to_string(i + 1) + " (" +
                          before.ToString() + ")");
    if (twin) twin->SetTable(before.position());
    std::optional<Frame> frame;
    // A live camera may hand out frames it buffered while the table moved: take the newest of a few.
    for (int k = 0; k < (twin ? 1 : 5); ++k) {
      GPOS_ASSIGN_OR_RETURN(std::optional<Frame> f, src->Next());
      if (!f) break;
      frame = std::move(f);
    }
    if (!frame) return UnavailableError("calibrate: the source " + src->description() + " ended before view " + std::to_string(i + 1));
    GPOS_RETURN_IF_ERROR(tick().status());
    const control::TableStatus after = *gate.last_status();
    if (std::fabs(after.position_mm - before.position_mm) > kStillMm ||
        std::fabs(after.height_mm - before.height_mm) > kStillMm || !after.AtStandstill())
      return FailedPreconditionError("calibrate: the table moved while view " + std::to_string(i + 1) + " was taken (" +
                          StateString(before.position()) + " -> " + StateString(after.position()) + "); nothing written");
    frame->table = after.position();  // what the table reports, not what was asked
    frame->id = static_cast<FrameId>(i);
    frame->timestamp = clock->Now();
    std::optional<Json> truth = src->has_truth() ? src->TruthForLastFrame() : std::nullopt;
    if (truth) (*truth)["id"] = frame->id;
    GPOS_RETURN_IF_ERROR(writer->Append(*frame, truth ? &*truth : nullptr));
    res.reported.push_back(after.position());
    GPOS_RETURN_IF_ERROR(audit->Append("view", clock->Now(),
                                       Json{{"view", i}, {"table_position_mm", after.position_mm},
                                            {"table_height_mm", after.height_mm},
                                            {"asked", plan[i] ? Json{{"position_mm", plan[i]->position_mm},
                                                                     {"height_mm", plan[i]->height_mm}}
                                                              : Json(nullptr)}}));
    std::cout << "  view " << (i + 1) << " taken: the table reports " << StateString(after.position()) << "\n";
  }
  GPOS_RETURN_IF_ERROR(writer->Finish());
  std::cout << "wrote " << o.views_dir << " (" << n << " views, table states as the table reported them; audit "
            << o.audit_path << ")\n";
  return res;
}

}  // namespace gpos::cli
