// apps/gpos/cmd_demo.cc: `gpos demo` (what `./run demo` runs): the whole system on a digital-twin
// scenario, end to end through the real Modbus TCP link: it starts the simulated table (a Modbus
// TCP server on 127.0.0.1, a free port) and runs the scenario through the runtime pipeline, the
// confirmation workflow and the motion gate (run_loop.h), the twin's table following the table's
// reported position. It prints when the gesture was seen and confirmed, the target in scanner mm,
// the motion, and the final error of the target point against the isocentre; writes an annotated
// video, the audit log and a summary; --json FILE writes {"scenario", "seed", "motions",
// "confirmed_at_s", "target_scanner_mm", "error_mm", "events": [...]} (and more).
//
// In hold mode (SAFETY 14, the default) the technician keeps the OK sign up while the table
// moves: for scenarios that hold an OK the demo lengthens the hold (sim:...&hold=H) to cover the
// dwell, the warning and the expected motion, so the motion can complete.
#include <cmath>
#include <filesystem>
#include <iostream>

#include "apps/gpos/commands.h"
#include "apps/gpos/run_loop.h"
#include "gpos/sim/scenario.h"

namespace gpos::cli {

void AddDemoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "demo", "Demo: a digital-twin scenario end to end — pipeline, confirmation, motion gate, simulated table over Modbus TCP");
  static std::string scenario = "ok_hold", out = "runs/demo", models = "models", json, enable = "hold";
  static uint64_t seed = 3;
  static int threads = 2;
  static bool trace = false;
  cmd->add_option("--scenario", scenario, "scenario (gpos simulate scenario --list)")->capture_default_str();
  cmd->add_option("--seed", seed, "scenario seed")->capture_default_str();
  cmd->add_option("--models", models, "folder with manifest.json and the models")->capture_default_str();
  cmd->add_option("--threads", threads, "backend threads per network")->capture_default_str();
  cmd->add_option("--enable", enable, "motion enable: hold | trigger")->capture_default_str();
  cmd->add_option("--out", out, "output folder (annotated.avi, audit.jsonl, summary.json, keyframe.png)")
      ->capture_default_str();
  cmd->add_option("--json", json, "also write the demo summary here");
  cmd->add_flag("--trace", trace, "print every frame's result line (2 per second)");
  cmd->footer(
      "Examples:\n"
      "  gpos demo\n"
      "  gpos demo --scenario patient_ok --seed 5 --json runs/patient_ok.json\n"
      "  gpos demo --scenario two_technicians --enable trigger");
  cmd->callback([] {
    std::filesystem::create_directories(out);
    RunArgs ra;
    auto e = workflow::ParseEnableMode(enable);
    if (!e.ok()) return Fail(e.status());
    ra.confirmation.enable = *e;
    auto player = sim::ScenarioPlayer::Create(scenario, seed, sim::DomainOptions{});
    if (!player.ok()) return Fail(player.status());
    std::string spec = "sim:" + scenario + "?seed=" + std::to_string(seed);
    double hold = 0;
    if (*e == workflow::EnableMode::kHold && player->ok_hold_s()) {
      hold = HoldForMotion(*player, ra.sim_model, ra.confirmation);
      spec += "&hold=" + std::to_string(static_cast<int>(std::ceil(hold)));
    }
    std::cout << "scenario " << scenario << " (seed " << seed << "): " << player->info().description << "\n"
              << "  expected: " << player->info().expected_outcome << ", " << player->info().expected_motions
              << " motion(s)" << (hold > 0 ? " (hold-to-run: the OK is held " + std::to_string(static_cast<int>(std::ceil(hold))) + " s)" : "")
              << "\n";
    if (player->target_scanner_mm()) {
      const Vec3d t = *player->target_scanner_mm();
      std::cout << "  true ring centre (scanner frame): " << t.x() << ", " << t.y() << ", " << t.z() << " mm\n";
    }
    ra.source = spec;
    ra.out = out;
    ra.quiet = !trace;
    ra.progress = !trace;
    ra.print_summary = false;
    ra.p.models_dir = models;
    ra.p.threads = threads;
    ra.table = "sim";
    ra.software = "gpos demo";
    auto summary = RunPipelineOnSource(ra);
    if (!summary.ok()) return Fail(summary.status());
    const Json& j = *summary;
    std::cout << "  table:     " << j["table"].get<std::string>() << "\n"
              << "  pipeline:  " << j["frames"].get<int64_t>() << " frames, " << j["pipeline_runs"].get<int64_t>()
              << " pipeline runs (" << j["mean_run_ms"].get<double>() << " ms each)\n";
    // The story, in order: workflow events and gate events.
    std::vector<std::pair<double, std::string>> story;
    for (const Json& ev : j["events"])
      story.emplace_back(ev["t_s"].get<double>(), "workflow " + ev["kind"].get<std::string>() +
                                                       (ev["reason"].get<std::string>().empty() ? "" : " (" + ev["reason"].get<std::string>() + ")"));
    for (const Json& ev : j["gate_events"])
      story.emplace_back(ev["t_s"].get<double>(), "gate " + ev["kind"].get<std::string>() + ": " + ev["detail"].get<std::string>());
    std::stable_sort(story.begin(), story.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    for (const auto& [t, what] : story) {
      char buf[32];
      std::snprintf(buf, sizeof(buf), "  %7.3f s  ", t);
      std::cout << buf << what << "\n";
    }
    Json demo = {{"scenario", scenario}, {"seed", seed}, {"enable", enable}, {"motions", j["motions"]},
                 {"events", j["events"]}, {"gate_events", j["gate_events"]}, {"stops", j["stops"]},
                 {"refusals", j["refusals"]}, {"expected_motions", player->info().expected_motions},
                 {"expected_outcome", player->info().expected_outcome}, {"table", j["table"]}};
    if (j.contains("confirmed_at_s")) {
      const Json& t = j["confirmed_target_scanner_mm"];
      demo["confirmed_at_s"] = j["confirmed_at_s"];
      demo["target_scanner_mm"] = t;
      demo["confirmed_spread_mm"] = j["confirmed_spread_mm"];
      std::cout << "  confirmed: at " << j["confirmed_at_s"].get<double>() << " s, track #" << j["confirmed_track"].get<int64_t>()
                << ", target " << t[0].get<double>() << ", " << t[1].get<double>() << ", " << t[2].get<double>()
                << " mm (scanner frame), spread " << j["confirmed_spread_mm"].get<double>() << " mm\n";
      if (j.contains("confirmed_target_error_mm")) {
        demo["truth_target_scanner_mm"] = j["truth_target_scanner_mm"];
        demo["target_error_mm"] = j["confirmed_target_error_mm"];
        std::cout << "             " << j["confirmed_target_error_mm"].get<double>()
                  << " mm from the true surface point under the ring\n";
      }
    } else {
      demo["confirmed_at_s"] = nullptr;
      demo["target_scanner_mm"] = nullptr;
      std::cout << "  confirmed: no\n";
    }
    for (const Json& c : j["commands"])
      std::cout << "  motion:    command " << c["command_id"].get<uint32_t>() << " at " << c["t_s"].get<double>()
                << " s, table " << c["from"]["position_mm"].get<double>() << " -> " << c["to"]["position_mm"].get<double>()
                << " mm, height " << c["from"]["height_mm"].get<double>() << " -> " << c["to"]["height_mm"].get<double>()
                << " mm (expected " << c["expected_s"].get<double>() << " s)\n";
    for (const Json& s : j["stops"])
      std::cout << "  stop:      at " << s["t_s"].get<double>() << " s: " << s["cause"].get<std::string>() << " ("
                << s["reason"].get<std::string>() << ")\n";
    if (j.contains("error_mm")) {
      demo["error_mm"] = j["error_mm"];
      demo["lateral_offset_mm"] = j["lateral_offset_mm"];
      demo["arrived_at_s"] = j["arrival"]["t_s"];
      std::cout << "  result:    arrived at " << j["arrival"]["t_s"].get<double>() << " s; the target point is "
                << j["error_mm"].get<double>() << " mm from the isocentre (vertical + longitudinal; lateral offset "
                << j["lateral_offset_mm"].get<double>() << " mm, which the table cannot correct)\n";
    } else {
      demo["error_mm"] = nullptr;
      std::cout << "  result:    " << (j["motions"].get<int>() == 0 ? "no motion" : "the motion did not complete") << "\n";
    }
    const int expected = player->info().expected_motions;
    // A "stop" scenario (bore_reach) expects its motion to be stopped: no arrival.
    const int expected_arrivals = player->info().expected_outcome == "stop" ? 0 : expected;
    const bool as_expected = j["motions"].get<int>() == expected && j["arrivals"].get<int>() == expected_arrivals;
    demo["as_expected"] = as_expected;
    std::cout << "  expected " << expected << " motion(s), made " << j["motions"].get<int>() << " (" << j["arrivals"].get<int>() << " completed)"
              << (as_expected ? ": as expected" : ": NOT as expected") << "\n"
              << "  outputs:   " << out << "/annotated.avi, audit.jsonl, summary.json, keyframe.png\n";
    if (!json.empty()) {
      Status s = WriteJsonFile(json, demo);
      if (!s.ok()) return Fail(s);
      std::cout << "  summary:   " << json << "\n";
    }
  });
}

}  // namespace gpos::cli
