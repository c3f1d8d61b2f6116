// apps/gpos/cmd_simulate.cc: `gpos simulate {scenario,dataset,preview,calibration}`.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <atomic>
#include <filesystem>
#include <thread>
#include <iostream>
#include <opencv2/imgcodecs.hpp>

#include "apps/gpos/calibrate_live.h"
#include "apps/gpos/commands.h"
#include "apps/gpos/run_loop.h"
#include "gpos/calib/charuco_calibration.h"
#include "gpos/core/parse.h"
#include "gpos/core/progress.h"
#include "gpos/io/recording.h"
#include "gpos/sim/calibration_views.h"
#include "gpos/sim/dataset.h"
#include "gpos/sim/preview.h"
#include "gpos/sim/scenario.h"
#include <opencv2/imgproc.hpp>

namespace gpos::cli {
namespace {

struct DomainFlags {
  std::string lighting = "random";
  std::string gloves = "random";
  double camera_height_m = 0.0;
  std::string resolution = "640x480";
};

void AddDomainFlags(CLI::App* cmd, DomainFlags& d) {
  cmd->add_option("--lighting", d.lighting, "normal|dim|dark|random")->capture_default_str();
  cmd->add_option("--gloves", d.gloves, "none|white|blue|purple|black|green|random")->capture_default_str();
  cmd->add_option("--camera-height", d.camera_height_m, "camera height above the floor in m (0 = random 2.0-3.0)")
      ->capture_default_str();
  cmd->add_option("--resolution", d.resolution, "frame size WxH")->capture_default_str();
}

StatusOr<sim::DomainOptions> ToDomain(const DomainFlags& f) {
  sim::DomainOptions d;
  d.lighting = f.lighting;
  d.gloves = f.gloves;
  d.camera_height_m = f.camera_height_m;
  GPOS_ASSIGN_OR_RETURN(auto wh, sim::ParseResolution(f.resolution));
  d.width_px = wh.first;
  d.height_px = wh.second;
  GPOS_RETURN_IF_ERROR(d.Validate());
  return d;
}

}  // namespace

// Renders a scenario into a gpos recording with truth.jsonl and scenario.json.
Status WriteScenarioRecording(const std::string& name, uint64_t seed, const sim::DomainOptions& domain,
                              const std::string& out, bool overwrite, int threads, bool quiet) {
  GPOS_ASSIGN_OR_RETURN(sim::ScenarioPlayer player, sim::ScenarioPlayer::Create(name, seed, domain));
  io::RecordingInfo info;
  info.camera = player.base_spec().room.camera;
  info.T_scanner_from_camera = player.base_spec().room.T_scanner_from_camera;
  info.source = "sim:" + name + "?seed=" + std::to_string(seed);
  info.has_truth = true;
  GPOS_ASSIGN_OR_RETURN(auto writer, io::RecordingWriter::Create(out, info, overwrite));
  std::optional<ProgressBar> bar;
  if (!quiet) bar.emplace("scenario " + name, player.frame_count(), "frames");
  // Frames are independent renders: make them on `threads` threads in chunks, append in order.
  const int n = player.frame_count();
  const int chunk = 4 * std::max(1, threads);
  for (int first = 0; first < n; first += chunk) {
    const int count = std::min(chunk, n - first);
    std::vector<sim::SimFrame> frames(count);
    std::atomic<int> next{0};
    auto worker = [&] {
      for (int k = next++; k < count; k = next++) frames[k] = player.Render(first + k, player.initial_table(), 1);
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    for (int k = 0; k < count; ++k) {
      const int i = first + k;
      Json truth = frames[k].truth.ToJson();
      const double t = i / player.fps();
      if (player.ok_hold_s()) truth["in_ok_hold"] = t >= player.ok_hold_s()->first && t < player.ok_hold_s()->second;
      GPOS_RETURN_IF_ERROR(writer->Append(frames[k].frame, &truth));
      if (bar) bar->Tick();
    }
  }
  GPOS_RETURN_IF_ERROR(writer->Finish());
  return WriteJsonFile(out + "/scenario.json", player.Describe());
}

void AddSimulateCommand(CLI::App& app) {
  auto* sim = app.add_subcommand("simulate", "The scan-room digital twin: scenarios, datasets, previews");
  sim->require_subcommand(1);
  sim->footer(
      "Examples:\n"
      "  gpos simulate scenario --list\n"
      "  gpos simulate scenario ok_hold --seed 3 --out runs/ok_hold\n"
      "  gpos simulate dataset --task detect --count 2000 --seed 1 --out data/detect_train\n"
      "  gpos simulate dataset --task benchmark --count 4000 --seed 7 --lighting dark --gloves random --out data/bench\n"
      "  gpos simulate preview --seed 1 --out docs/images/twin_preview.png\n"
      "  gpos simulate calibration --seed 1 --positions 8 --out runs/calib_views");

  // --- scenario ---
  {
    auto* cmd = sim->add_subcommand("scenario", "Render a scripted scenario into a recording (frames + truth)");
    static std::string name, out;
    static uint64_t seed = 0;
    static bool list = false, overwrite = false;
    static int threads = 2;
    static DomainFlags dom;
    cmd->add_option("name", name, "scenario name (see --list)");
    cmd->add_flag("--list", list, "list the scenarios and what each expects");
    cmd->add_option("--seed", seed, "seed of the scene and its animation")->capture_default_str();
    cmd->add_option("--out", out, "output recording folder");
    cmd->add_option("--threads", threads, "render threads")->capture_default_str();
    cmd->add_flag("--overwrite", overwrite, "replace an existing output folder");
    AddDomainFlags(cmd, dom);
    cmd->footer("Examples:\n  gpos simulate scenario --list\n  gpos simulate scenario ok_hold --seed 3 --out runs/ok_hold\n"
                "  gpos simulate scenario patient_ok --seed 1 --lighting dim --out runs/patient_ok");
    cmd->callback([] {
      if (list) {
        for (const auto& s : sim::ScenarioCatalog())
          std::cout << s.name << "\n    " << s.description << "\n    expects: " << s.expected_outcome << ", "
                    << s.expected_motions << " motion(s)" << (s.patient_originated ? ", patient-originated" : "")
                    << "\n";
        return;
      }
      if (name.empty()) return Fail(InvalidArgumentError("simulate scenario: give a scenario NAME (or --list)"));
      if (out.empty()) return Fail(InvalidArgumentError("simulate scenario: --out DIR is required"));
      auto d = ToDomain(dom);
      if (!d.ok()) return Fail(d.status());
      Status s = WriteScenarioRecording(name, seed, *d, out, overwrite, threads, false);
      if (!s.ok()) return Fail(s);
      std::cout << "wrote " << out << " (" << name << ", seed " << seed << ")\n";
    });
  }

  // --- dataset ---
  {
    auto* cmd = sim->add_subcommand("dataset", "Generate a training or benchmark dataset");
    static std::string task = "detect", out;
    static sim::DatasetOptions o;
    static DomainFlags dom;
    cmd->add_option("--task", task, "detect|hands|benchmark")->capture_default_str();
    cmd->add_option("--count", o.count, "frames (detect, benchmark) or crops (hands)")->capture_default_str();
    cmd->add_option("--seed", o.seed, "dataset seed")->capture_default_str();
    cmd->add_option("--out", out, "output folder (written as OUT.partial, renamed when complete)")->required();
    cmd->add_option("--threads", o.threads, "worker threads (output is identical for any count)")->capture_default_str();
    cmd->add_option("--crop-size", o.crop_size_px, "hands: crop side in px")->capture_default_str();
    cmd->add_option("--crop-scale", o.crop_scale, "hands: crop side / max(box w, h)")->capture_default_str();
    cmd->add_option("--ok-fraction", o.ok_fraction, "hands: maximum share of OK crops")->capture_default_str();
    cmd->add_option("--okay-fraction", o.okay_fraction, "benchmark: share of okay frames")->capture_default_str();
    cmd->add_option("--held-almost-ok-fraction", o.held_almost_ok_fraction,
                    "hands, benchmark: share of the OK-holding technicians shown with an almost-OK (ring open 8.5-24.5 mm) "
                    "held as the OK would be: the hardest negative (0 keeps earlier seeds' data unchanged)")
        ->capture_default_str();
    cmd->add_option("--second-ok-fraction", o.second_ok_fraction,
                    "hands: share of the OK-holding frames in which a second technician holds an OK too, "
                    "beside the first (the two_ok scene; 0 keeps earlier seeds' data unchanged)")
        ->capture_default_str();
    cmd->add_flag("--overwrite", o.overwrite, "replace an existing output folder");
    cmd->add_flag("--quiet", o.quiet, "no progress bar");
    AddDomainFlags(cmd, dom);
    cmd->footer("Examples:\n  gpos simulate dataset --task detect --count 2000 --seed 1 --out data/detect_train\n"
                "  gpos simulate dataset --task hands --count 20000 --seed 2 --out data/hands_train\n"
                "  gpos simulate dataset --task benchmark --count 4000 --seed 7 --lighting dark --out data/bench_dark\n"
                "  gpos simulate dataset --task hands --count 8000 --seed 303 --held-almost-ok-fraction 0.7 --out data/hands_hard\n"
                "  gpos simulate dataset --task hands --count 6000 --seed 308 --second-ok-fraction 1 --ok-fraction 0.3 --out data/hands_second_ok");
    cmd->callback([] {
      auto t = sim::ParseDatasetTask(task);
      if (!t.ok()) return Fail(t.status());
      auto d = ToDomain(dom);
      if (!d.ok()) return Fail(d.status());
      o.task = *t;
      o.out = out;
      o.domain = *d;
      auto stats = sim::WriteDataset(o);
      if (!stats.ok()) return Fail(stats.status());
      std::cout << "wrote " << out << ": " << stats->items << " " << (o.task == sim::DatasetTask::kHands ? "crops" : "frames")
                << " from " << stats->frames << " frames, " << stats->hands << " hands (median " << stats->hand_size_px_median
                << " px), " << stats->ok_items << (o.task == sim::DatasetTask::kHands ? " OK crops" : " okay frames")
                << ", " << stats->seconds << " s (" << stats->frames / std::max(1e-9, stats->seconds) << " frames/s)\n";
    });
  }

  // --- calibration ---
  {
    auto* cmd = sim->add_subcommand(
        "calibration", "Views of the ChArUco calibration board on the table at N table positions (a recording)");
    static sim::PanelViewsOptions o;
    static calib::BoardSpec board;
    static std::string out, board_file, resolution = "1280x960", tables, shift;
    static bool overwrite = false;
    static double texels_per_mm = 2.0, print_blur_mm = 3.0;
    o.threads = 2;
    o.positions = 8;
    cmd->add_option("--out", out, "output recording folder")->required();
    cmd->add_option("--seed", o.seed, "seed of the room (camera, lights, sensor) and the positions")->capture_default_str();
    cmd->add_option("--positions", o.positions, "table states (views), spread over the travel")->capture_default_str();
    cmd->add_option("--tables", tables, "exact table states instead, POSITION:HEIGHT mm, comma separated (-600:-300,...)");
    cmd->add_option("--camera-shift-mm", shift, "move the true camera by X,Y,Z mm (scanner frame) after choosing the views");
    cmd->add_option("--sensor-key", o.sensor_key, "sensor noise stream of the views")->capture_default_str();
    cmd->add_option("--resolution", resolution, "frame size WxH")->capture_default_str();
    cmd->add_option("--camera-height", o.camera_height_m, "camera height above the floor in m (0 = random 2.0-3.0)")
        ->capture_default_str();
    cmd->add_option("--position-min", o.position_min_mm, "table travel: lowest position, mm")->capture_default_str();
    cmd->add_option("--position-max", o.position_max_mm, "table travel: highest position, mm")->capture_default_str();
    cmd->add_option("--height-min", o.height_min_mm, "table travel: lowest height, mm")->capture_default_str();
    cmd->add_option("--height-max", o.height_max_mm, "table travel: highest height, mm")->capture_default_str();
    cmd->add_option("--board", board_file, "board + jig JSON (gpos calibrate --board); default: the standard board");
    cmd->add_option("--texels-per-mm", texels_per_mm, "board texture resolution")->capture_default_str();
    cmd->add_option("--print-blur-mm", print_blur_mm, "texture pre-filter (Gaussian sigma, mm)")->capture_default_str();
    cmd->add_option("--threads", o.threads, "render threads")->capture_default_str();
    cmd->add_flag("--overwrite", overwrite, "replace an existing output folder");
    cmd->footer(
        "Examples:\n"
        "  gpos simulate calibration --seed 1 --positions 8 --out runs/calib_views\n"
        "  gpos simulate calibration --seed 1 --tables=-600:-300 --camera-shift-mm 3,0,0 --out runs/calib_moved\n"
        "Writes colour, depth, the table state of every frame, the TRUE camera and T_scanner_camera\n"
        "(recording.json) and truth.jsonl (T_scanner_camera_true, T_scanner_panel). docs/calibration.md.");
    cmd->callback([] {
      if (!board_file.empty()) {
        auto b = calib::LoadBoardFile(board_file);
        if (!b.ok()) return Fail(b.status());
        board = *b;
      }
      auto wh = sim::ParseResolution(resolution);
      if (!wh.ok()) return Fail(wh.status());
      o.width_px = wh->first;
      o.height_px = wh->second;
      o.tables.clear();
      if (!tables.empty()) {
        auto t = ParseTableStates(tables, "--tables");
        if (!t.ok()) return Fail(t.status());
        o.tables = *t;
      }
      o.camera_motion = Isometry3d::Identity();
      if (!shift.empty()) {
        const auto t = ParseFiniteTriple(shift);
        if (!t) return Fail(InvalidArgumentError("--camera-shift-mm: '" + shift + "' is not X,Y,Z (mm)"));
        o.camera_motion.translation() = Vec3d((*t)[0], (*t)[1], (*t)[2]) * 1e-3;
      }
      auto panel = BoardPanel(board, texels_per_mm, print_blur_mm);
      if (!panel.ok()) return Fail(panel.status());
      sim::PanelViews plan;
      Status s = sim::WritePanelRecording(out, *panel, o, overwrite, &plan);
      if (!s.ok()) return Fail(s);
      std::cout << "board: " << board.Describe() << "\n";
      for (size_t i = 0; i < plan.tables.size(); ++i)
        std::cout << "  frame " << i << ": table position " << plan.tables[i].position_mm << " mm, height "
                  << plan.tables[i].height_mm << " mm\n";
      const Isometry3d& T = plan.spec.room.T_scanner_from_camera;
      const Vec3d c = T.translation() * 1000.0;
      std::cout << "true camera: " << plan.spec.room.camera.width_px << "x" << plan.spec.room.camera.height_px
                << ", centre (" << c.x() << ", " << c.y() << ", " << c.z() << ") mm in the scanner frame"
                << (shift.empty() ? "" : " (shifted by " + shift + " mm)") << "\n"
                << "wrote " << out << " (" << plan.tables.size() << " frames, seed " << o.seed << ")\n";
    });
  }

  // --- preview ---
  {
    auto* cmd = sim->add_subcommand("preview", "Contact sheet of twin frames with the truth drawn on");
    static sim::PreviewOptions o;
    static std::string out;
    static DomainFlags dom;
    cmd->add_option("--seed", o.seed, "seed")->capture_default_str();
    cmd->add_option("--out", out, "output PNG")->required();
    cmd->add_option("--count", o.count, "frames on the sheet")->capture_default_str();
    cmd->add_option("--columns", o.columns, "tiles per row")->capture_default_str();
    cmd->add_option("--threads", o.threads, "render threads")->capture_default_str();
    AddDomainFlags(cmd, dom);
    cmd->footer("Example:\n  gpos simulate preview --seed 1 --out docs/images/twin_preview.png");
    cmd->callback([] {
      auto d = ToDomain(dom);
      if (!d.ok()) return Fail(d.status());
      o.domain = *d;
      auto sheet = sim::RenderPreviewSheet(o);
      if (!sheet.ok()) return Fail(sheet.status());
      std::filesystem::path p(out);
      if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
      // Write next to the target with the same extension (it picks the encoder), then rename.
      const std::string ext = p.has_extension() ? p.extension().string() : std::string(".png");
      const std::string tmp = (p.parent_path() / ("." + p.stem().string() + ".tmp" + ext)).string();
      if (!cv::imwrite(tmp, *sheet) || std::rename(tmp.c_str(), out.c_str()) != 0)
        return Fail(DataLossError(out + ": cannot write the image (is the extension .png or .jpg?)"));
      std::cout << "wrote " << out << " (" << sheet->cols << "x" << sheet->rows << ")\n";
    });
  }
}

}  // namespace gpos::cli
