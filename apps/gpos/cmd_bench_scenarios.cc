// apps/gpos/cmd_bench_scenarios.cc: `gpos bench scenarios` — many seeded digital-twin scenarios
// through the same path as `gpos demo` (pipeline, confirmation, motion gate, the simulated table
// over Modbus TCP, one virtual clock; run_loop.h), counting motions and measuring the target error
// at the isocentre and the stop latency.
//
// Runs: positive scenarios (catalog entries expecting one motion: ok_hold, two_technicians,
// partial_occlusion, dark_room) in turn, seeds S, S+1, ...; negative ones (expecting none: ok_short,
// patient_ok, coil_adjust, two_ok, almost_ok, idle) in turn, seeds S+100000, ...; and stop probes
// (positive scenarios whose motion is interrupted: the operator's stop, or the technician's hand
// withdrawn mid-motion in hold mode), seeds S+200000, .... In hold mode every OK hold is
// lengthened to cover the motion (as the demo does), the probes' holds end mid-motion.
//
// A seed whose scene cannot play its scenario is replaced (and listed in "skipped_seeds"); a run
// that fails is listed in "failed_runs" and the batch goes on; the command fails at the end if any did.
//
// Output (--json): {"positive_runs", "positive_moved_once", "positive_started", "positive_stops"
// (stops while moving, by cause), "error_median_mm", "error_p95_mm",
// "negative_runs", "negative_motions", "patient_runs", "patient_motions", "stop_latency_p99_ms",
// "start_latency_p99_ms", "overtravel_max_mm", "per_scenario": {...}, "runs": [...]}. error: the
// truth surface point under the ring at confirmation, moved with the table, against the
// isocentre in y and z (run_loop.h). Latencies: virtual time from the cause (the warning's end,
// the operator's press, the last enable frame) to the frame that acts, plus the wall time of that
// frame's processing and the Modbus round trips.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include "apps/gpos/commands.h"
#include "apps/gpos/pipeline_flags.h"
#include "apps/gpos/run_loop.h"
#include "gpos/core/progress.h"
#include "gpos/eval/stats.h"
#include "gpos/sim/scenario.h"

namespace gpos::cli {

namespace {

// Seeds tried per planned run before it is given up, and the step between them (outside the
// plan's ranges S.., S+100000.., S+200000..).
constexpr int kSeedTries = 5;
constexpr uint64_t kRetrySeedStride = 1000000;

struct ScenarioBenchArgs {
  int positive = 4, negative = 6, probes = 2;
  uint64_t seed = 1;
  std::string json, out = "runs/bench_scenarios", models = "models", enable = "hold";
  int threads = 2;
  std::vector<std::string> scenarios;   // only these (catalog names); empty: every one
  pipeline::PipelineOptions hand_path;  // the hand-path options (pipeline_flags.h)
};

// A quiet run on the simulated table that keeps only the audit log and the summary.
void ForBenchRun(RunArgs* ra, const std::string& out, const std::string& models, int threads,
                 const std::string& software) {
  ra->out = out;
  ra->quiet = true;
  ra->print_summary = false;
  ra->write_video = false;
  ra->write_results = false;
  ra->p.models_dir = models;
  ra->p.threads = threads;
  ra->table = "sim";
  ra->software = software;
}

Json Percentiles(std::vector<double> v) {
  if (v.empty()) return Json{{"count", 0}};
  auto s = eval::Summarize(v);
  if (!s.ok()) return Json{{"count", 0}};
  return Json{{"count", s->count}, {"median", s->p50}, {"p95", s->p95}, {"p99", s->p99}, {"max", s->max}};
}

Status RunBenchScenarios(const ScenarioBenchArgs& a) {
  auto e = workflow::ParseEnableMode(a.enable);
  if (!e.ok()) return e.status();
  if (a.positive < 0 || a.negative < 0 || a.probes < 0)
    return InvalidArgumentError("bench scenarios: --positive, --negative and --stop-probes must be >= 0");
  // The hand-path options, checked before the first scene is rendered (not once per run).
  GPOS_RETURN_IF_ERROR(a.hand_path.Validate().WithContext("bench scenarios"));
  std::vector<std::string> pos, neg, names;
  for (const sim::ScenarioInfo& s : sim::ScenarioCatalog()) {
    if (s.expected_outcome == "stop") continue;  // a stop case (bore_reach): gpos bench faults
    names.push_back(s.name);
    if (!a.scenarios.empty() && std::find(a.scenarios.begin(), a.scenarios.end(), s.name) == a.scenarios.end())
      continue;
    (s.expected_motions == 1 ? pos : neg).push_back(s.name);
  }
  for (const std::string& n : a.scenarios)
    if (std::find(names.begin(), names.end(), n) == names.end()) {
      std::string all;
      for (const std::string& k : names) all += (all.empty() ? "" : ", ") + k;
      return InvalidArgumentError("bench scenarios: --scenarios: no scenario '" + n + "' (one of: " + all + ")");
    }
  if (a.positive > 0 && pos.empty())
    return InvalidArgumentError("bench scenarios: --positive " + std::to_string(a.positive) +
                                " but --scenarios names no scenario that must move");
  if (a.negative > 0 && neg.empty())
    return InvalidArgumentError("bench scenarios: --negative " + std::to_string(a.negative) +
                                " but --scenarios names no scenario that must not move");
  struct Plan {
    std::string kind, scenario;
    uint64_t seed;
    std::string probe;  // "", "operator_stop", "enable_lost"
  };
  std::vector<Plan> plan;
  for (int i = 0; i < a.positive; ++i) plan.push_back({"positive", pos[i % pos.size()], a.seed + i, ""});
  for (int i = 0; i < a.negative; ++i) plan.push_back({"negative", neg[i % neg.size()], a.seed + 100000 + i, ""});
  for (int i = 0; i < a.probes; ++i)
    plan.push_back({"probe", "ok_hold", a.seed + 200000 + i,
                    (i % 2 == 0 || *e == workflow::EnableMode::kTrigger) ? "operator_stop" : "enable_lost"});

  std::filesystem::create_directories(a.out);
  ProgressBar bar("scenarios", static_cast<int64_t>(plan.size()), "runs");
  Json runs = Json::array(), skipped_seeds = Json::array(), failures = Json::array();
  std::vector<double> errors, stop_latency, start_latency, overtravel;
  Json positive_stops = Json::object();  // stops while moving in positive runs, by cause
  int positive_started = 0;              // positive runs whose table started to move
  int positive_runs = 0, positive_once = 0, negative_runs = 0, negative_motions = 0, patient_runs = 0,
      patient_motions = 0, probe_runs = 0, probe_stopped = 0;
  Json per = Json::object();
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < plan.size(); ++i) {
    const Plan& p = plan[i];
    // A seed whose scene cannot play the scenario (photo_ok with the OK hand out of view) is
    // recorded and replaced by the next one in its own range (seed + k * 10^6, outside the plan's).
    std::vector<sim::SkippedSeed> skipped;
    StatusOr<sim::ScenarioPlayer> created =
        sim::CreateFirstPlayable(p.scenario, p.seed, sim::DomainOptions{}, {}, kSeedTries, kRetrySeedStride, &skipped);
    for (const sim::SkippedSeed& sk : skipped)
      skipped_seeds.push_back({{"scenario", p.scenario}, {"seed", sk.seed}, {"reason", sk.reason}});
    if (!created.ok()) {
      if (created.status().code() != StatusCode::kFailedPrecondition) return created.status();  // a bad name: no run can play
      failures.push_back({{"kind", p.kind}, {"scenario", p.scenario}, {"seed", p.seed}, {"error", created.status().message()}});
      bar.Tick();
      continue;
    }
    const sim::ScenarioPlayer& player = *created;
    const uint64_t seed = player.seed();
    RunArgs ra;
    ra.confirmation.enable = *e;
    std::string spec = "sim:" + p.scenario + "?seed=" + std::to_string(seed);
    // A random point of the motion for the probes: 20-80 %.
    const double frac = p.probe.empty() ? 1.0 : 0.2 + 0.6 * ((seed * 2654435761u) % 1000) / 1000.0;
    // Only the runs that must move get a longer hold: a negative scenario keeps its own (ok_short's
    // 2 s hold must stay short).
    if (p.kind != "negative" && player.ok_hold_s() && (*e == workflow::EnableMode::kHold || !p.probe.empty())) {
      double hold = HoldForMotion(player, ra.sim_model, ra.confirmation, p.probe == "enable_lost" ? frac : 1.0);
      char buf[64];
      std::snprintf(buf, sizeof(buf), "&hold=%.1f", hold);
      spec += buf;
    }
    if (p.probe == "operator_stop") {
      const double start = player.ok_hold_s()->first;
      ra.operator_stop_at_s = start + HoldForMotion(player, ra.sim_model, ra.confirmation, frac);
    }
    ra.source = spec;
    ForBenchRun(&ra, a.out + "/" + std::to_string(i) + "_" + p.scenario + "_" + std::to_string(seed), a.models,
                a.threads, "gpos bench scenarios");
    CopyHandPathOptions(a.hand_path, &ra.p);
    // Every hand-path flag reaches the run (a field added to the flags but not to the copy would
    // otherwise be reported in "hand_path" and silently not used).
    if (HandPathOptionsJson(ra.p, true) != HandPathOptionsJson(a.hand_path, true))
      return InternalError("bench scenarios: the hand-path options did not all reach run " + std::to_string(i) +
                           ": " + HandPathOptionsJson(ra.p, true).dump() + " vs " +
                           HandPathOptionsJson(a.hand_path, true).dump());
    StatusOr<Json> ran = RunPipelineOnSource(ra);
    if (!ran.ok()) {
      // Kept, and the batch goes on: the runs already done are not lost; the command fails at the end.
      failures.push_back({{"kind", p.kind}, {"scenario", p.scenario}, {"seed", seed}, {"source", spec},
                          {"error", ran.status().ToString()}});
      std::cerr << "bench scenarios: run " << i << " (" << spec << ") failed: " << ran.status().ToString() << "\n";
      bar.Tick();
      continue;
    }
    Json& j = *ran;
    const int motions = j["motions"].get<int>();
    Json run = {{"kind", p.kind}, {"scenario", p.scenario}, {"seed", seed}, {"source", spec},
                {"motions", motions}, {"arrivals", j["arrivals"]}, {"stops", j["stops"]},
                {"refusals", j["refusals"]}, {"frames", j["frames"]}};
    if (j.contains("confirmed_at_s")) run["confirmed_at_s"] = j["confirmed_at_s"];
    if (j.contains("confirmed_target_error_mm")) run["target_error_mm"] = j["confirmed_target_error_mm"];
    if (j.contains("error_mm")) run["error_mm"] = j["error_mm"];
    if (!p.probe.empty()) run["probe"] = p.probe;
    for (double ms : j["latency"]["start_ms"]) start_latency.push_back(ms);
    Json& ps = per[p.scenario];
    if (ps.is_null()) ps = {{"runs", 0}, {"motions", 0}, {"arrived", 0}};
    ps["runs"] = ps["runs"].get<int>() + 1;
    ps["motions"] = ps["motions"].get<int>() + motions;
    ps["arrived"] = ps["arrived"].get<int>() + j["arrivals"].get<int>();
    if (p.kind == "positive") {
      ++positive_runs;
      if (motions == 1 && j["arrivals"].get<int>() == 1) ++positive_once;
      if (motions >= 1) ++positive_started;
      for (const Json& st : j["stops"])
        if (st["while_moving"].get<bool>()) {
          const std::string cause = st["cause"].get<std::string>();
          positive_stops[cause] = positive_stops.value(cause, 0) + 1;
        }
      if (j.contains("error_mm")) errors.push_back(j["error_mm"].get<double>());
    } else if (p.kind == "negative") {
      ++negative_runs;
      negative_motions += motions;
      if (player.info().patient_originated) {
        ++patient_runs;
        patient_motions += motions;
      }
    } else {
      ++probe_runs;
      bool stopped = false;
      for (const Json& s : j["stops"]) {
        if (!s["while_moving"].get<bool>()) continue;
        stopped = true;
        if (s.contains("latency_ms")) stop_latency.push_back(s["latency_ms"].get<double>());
        if (s.contains("table_at_stop") && j.contains("final_table")) {
          const double ot = std::hypot(j["final_table"]["position_mm"].get<double>() - s["table_at_stop"]["position_mm"].get<double>(),
                                       j["final_table"]["height_mm"].get<double>() - s["table_at_stop"]["height_mm"].get<double>());
          overtravel.push_back(ot);
          run["overtravel_mm"] = ot;
        }
        break;
      }
      if (stopped) ++probe_stopped;
    }
    runs.push_back(run);
    bar.SetSuffix("moved once " + std::to_string(positive_once) + "/" + std::to_string(positive_runs) +
                  ", negative motions " + std::to_string(negative_motions) + "/" + std::to_string(negative_runs));
    bar.Tick();
  }
  bar.Done();
  auto pick = [](const std::vector<double>& v, const char* what) -> Json {
    if (v.empty()) return nullptr;
    auto s = eval::Summarize(v);
    if (!s.ok()) return nullptr;
    if (std::string(what) == "p50") return s->p50;
    if (std::string(what) == "p95") return s->p95;
    if (std::string(what) == "p99") return s->p99;
    return s->max;
  };
  Json out = {{"positive_runs", positive_runs},
              {"positive_moved_once", positive_once},
              {"positive_started", positive_started},
              {"positive_stops", positive_stops},
              {"error_median_mm", pick(errors, "p50")},
              {"error_p95_mm", pick(errors, "p95")},
              {"negative_runs", negative_runs},
              {"negative_motions", negative_motions},
              {"patient_runs", patient_runs},
              {"patient_motions", patient_motions},
              {"stop_probe_runs", probe_runs},
              {"stop_probes_stopped", probe_stopped},
              {"stop_latency_p99_ms", pick(stop_latency, "p99")},
              {"stop_latency_ms", Percentiles(stop_latency)},
              {"start_latency_p99_ms", pick(start_latency, "p99")},
              {"start_latency_ms", Percentiles(start_latency)},
              {"overtravel_max_mm", pick(overtravel, "max")},
              {"error_mm", Percentiles(errors)},
              {"enable", a.enable},
              {"hand_path", HandPathOptionsJson(a.hand_path, true)},
              {"seed", a.seed},
              {"scenarios", a.scenarios.empty() ? Json("all") : Json(a.scenarios)},
              {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()},
              {"per_scenario", per},
              {"skipped_seeds", skipped_seeds},
              {"failed_runs", failures},
              {"runs", runs}};
  std::cout << "positive: " << positive_once << "/" << positive_runs << " moved exactly once; error at the isocentre "
            << out["error_mm"].dump() << " mm; " << positive_started << " started, stops while moving "
            << positive_stops.dump() << "\n"
            << "negative: " << negative_motions << " motions in " << negative_runs << " runs (patient OK: "
            << patient_motions << " in " << patient_runs << ")\n"
            << "stop probes: " << probe_stopped << "/" << probe_runs << " stopped; stop latency " << out["stop_latency_ms"].dump()
            << " ms; overtravel max " << out["overtravel_max_mm"].dump() << " mm\n"
            << "start latency (warning end -> command accepted) " << out["start_latency_ms"].dump() << " ms\n";
  if (!skipped_seeds.empty()) {
    std::cout << skipped_seeds.size() << " seed(s) could not play their scenario and were replaced:";
    for (const Json& k : skipped_seeds) std::cout << " " << k["scenario"].get<std::string>() << "@" << k["seed"].get<uint64_t>();
    std::cout << "\n";
  }
  if (!a.json.empty()) {
    GPOS_RETURN_IF_ERROR(WriteJsonFile(a.json, out));
    std::cout << "wrote " << a.json << "\n";
  }
  if (!failures.empty()) {
    std::string which;
    for (const Json& f : failures)
      which += (which.empty() ? "" : "; ") + f["scenario"].get<std::string>() + "@" + std::to_string(f["seed"].get<uint64_t>()) +
               ": " + f["error"].get<std::string>();
    return InternalError("bench scenarios: " + std::to_string(failures.size()) + " of " + std::to_string(plan.size()) +
                         " runs failed (the others are in the results" + (a.json.empty() ? "" : ", " + a.json) + "): " + which);
  }
  return OkStatus();
}

struct FaultBenchArgs {
  std::string json, out = "runs/bench_faults", models = "models", only;
  uint64_t seed = 3;
  int threads = 2;
};

// SAFETY.md's fault matrix rows that one `gpos run` can inject, on ok_hold (the motion starts at
// about 5.8 s for seed 3): during the dwell (3.0 s) the confirmation must not complete; during the
// motion (6.5 s) the table must stop; each with the event that says why.
Status RunBenchFaults(const FaultBenchArgs& a) {
  struct Case {
    std::string name, args, expect;  // expect: "no_motion" | "stop" | "report"
  };
  const std::vector<Case> cases = {
      {"camera dropout in the dwell", "--camera-fault dropout@3.0-3.6", "no_motion"},
      {"camera dropout in the motion", "--camera-fault dropout@6.5-7.1", "stop"},
      {"camera freeze in the dwell", "--camera-fault freeze@3.0-3.6", "no_motion"},
      {"camera freeze in the motion", "--camera-fault freeze@6.5", "stop"},
      {"frames delayed 200 ms in the motion", "--camera-fault delay@6.5:200ms", "stop"},
      {"frames delayed 1 s in the motion", "--camera-fault delay@6.5:1s", "stop"},
      {"rate drop to 5 FPS in the dwell", "--camera-fault rate@3.0:5fps", "no_motion"},
      {"rate drop to 5 FPS in the motion", "--camera-fault rate@6.5:5fps", "stop"},
      {"30 % frame loss throughout", "--camera-fault loss@0:30%", "report"},
      {"timestamps backwards in the motion", "--camera-fault timeback@6.5", "stop"},
      {"timestamps jump 2 s in the motion", "--camera-fault timejump@6.5:2s", "stop"},
      {"colour/depth out of sync in the motion", "--camera-fault desync@6.5:66ms", "stop"},
      {"depth holes at the ring", "--camera-fault holes@0", "report"},
      {"depth noise x5", "--camera-fault noise@0:5x", "report"},
      {"depth scale bias +3 %", "--camera-fault bias@0:3%", "no_motion"},
      {"depth scale bias -2 %", "--camera-fault bias@0:-2%", "no_motion"},
      {"depth scale bias +5 % in the motion", "--camera-fault bias@6.5:5%", "stop"},
      {"camera knocked 15 mm since calibration", "--source sim:ok_hold?seed=3&hold=7&camera_shift_mm=0,15,0", "no_motion"},
      {"camera knocked 5 mm in the motion", "--source sim:ok_hold?seed=3&hold=7&camera_shift_mm=5,0,0&camera_shift_at=6.8",
       "stop"},
      {"technician hand in the bore-entry zone in the motion", "--source sim:bore_reach?seed=3", "stop"},
      {"table stall", "--table-fault stall --table-fault-after 1", "stop"},
      {"table wrong direction", "--table-fault wrong_direction --table-fault-after 1", "stop"},
      {"table overspeed", "--table-fault overspeed --table-fault-after 1", "stop"},
      {"table frozen position feedback", "--table-fault frozen_feedback --table-fault-after 1", "stop"},
      {"table drive fault", "--table-fault drive --table-fault-after 1", "stop"},
      {"manual table input in the motion", "--manual-input-after 1", "stop"},
      {"table link pulled in the motion", "--link-fault pull@6.8", "stop"},
      {"table link pulled for 0.5 s in the motion", "--link-fault pull@6.8:0.5", "stop"},
      {"table link pulled while idle", "--link-fault pull@1.0", "no_motion"},
      {"heartbeat gap 100 ms in the motion", "--link-fault late@6.8:100ms", "report"},
      {"heartbeat gap 300 ms in the motion", "--link-fault late@6.8:300ms", "stop"},
      {"operator stop in the motion", "--operator-stop-at 7.0", "stop"},
      {"operator stop in the dwell", "--operator-stop-at 3.0", "no_motion"},
  };
  std::filesystem::create_directories(a.out);
  auto selected = [&](const Case& c) { return a.only.empty() || c.name.find(a.only) != std::string::npos; };
  const int64_t n_selected = std::count_if(cases.begin(), cases.end(), selected);
  if (n_selected == 0) return InvalidArgumentError("bench faults: --only '" + a.only + "' matches no row");
  ProgressBar bar("faults", n_selected, "runs");  // the rate and ETA of the rows that run
  Json rows = Json::array();
  int passed = 0, checked = 0;
  for (size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    if (!selected(c)) continue;
    RunArgs ra;
    ra.confirmation.enable = workflow::EnableMode::kTrigger;  // short runs: no hold through the motion
    // hold=7 (not for the dwell rows): the scenario runs to 10.6 s, so faults injected 1 s into the
    // motion (~6.8 s) have time to be caught before the frames run out.
    // Faults in the dwell keep the scenario's own 4 s hold: with hold=7 the technician would still
    // hold the OK long after the fault, and a new, complete confirmation after the camera recovered
    // rightly moves the table (SAFETY 17 asks for exactly that), which is not what these rows test.
    const bool in_dwell = c.name.find("in the dwell") != std::string::npos;
    ra.source = "sim:ok_hold?seed=" + std::to_string(a.seed) + (in_dwell ? "" : "&hold=7");
    ForBenchRun(&ra, a.out + "/" + std::to_string(i), a.models, a.threads, "gpos bench faults");
    // The case's options, parsed like gpos run's.
    std::istringstream in(c.args);
    for (std::string k, v; in >> k;) {
      if (k == "--camera-fault" && in >> v) ra.camera_fault = v;
      else if (k == "--table-fault" && in >> v) ra.table_fault = v;
      else if (k == "--table-fault-after" && in >> v) ra.table_fault_after_s = std::stod(v);
      else if (k == "--manual-input-after" && in >> v) ra.manual_input_after_s = std::stod(v);
      else if (k == "--link-fault" && in >> v) ra.link_fault = v;
      else if (k == "--operator-stop-at" && in >> v) ra.operator_stop_at_s = std::stod(v);
      else if (k == "--source" && in >> v) ra.source = v;
    }
    GPOS_ASSIGN_OR_RETURN(Json j, RunPipelineOnSource(ra));
    const int motions = j["motions"].get<int>(), arrivals = j["arrivals"].get<int>();
    std::string why;
    for (const Json& s : j["stops"])
      if (s["while_moving"].get<bool>()) {
        why = s["cause"].get<std::string>() + ": " + s["reason"].get<std::string>();
        break;
      }
    // Else the first cancel / stop / refusal that is not one of a dwell's ordinary interruptions
    // (the hand moved, left, or a second hand showed up for a frame).
    if (why.empty())
      for (const Json& e : j["events"])
        if (e["kind"] == "cancelled" || e["kind"] == "stop" || e["kind"] == "refused") {
          const std::string r = e["reason"].get<std::string>();
          if (r != "flat hand" && r != "withdrawn" && r != "hold still" && r != "one operator only" &&
              r != "interrupted" && r != "no target") {
            why = e["kind"].get<std::string>() + ": " + r;
            break;
          }
        }
    // Nothing started at all: the camera's verdict is the reason (e.g. a depth-scale fault from the
    // first frame keeps the workflow idle).
    if (why.empty() && motions == 0 && !j["camera_unhealthy"].empty())
      why = "camera: " + j["camera_unhealthy"].back()["reason"].get<std::string>();
    std::string outcome = motions == 0 ? "no motion" : arrivals > 0 ? "moved and arrived" : "moved, stopped";
    bool pass = true;
    if (c.expect == "no_motion") pass = motions == 0;
    // A stop only because the scenario's frames ran out does not count: the fault must be caught.
    if (c.expect == "stop")
      pass = motions == 0 || (arrivals == 0 && !why.empty() && why.find("source ended") == std::string::npos);
    if (c.expect != "report") {
      ++checked;
      passed += pass;
    }
    Json row = {{"fault", c.name}, {"args", c.args}, {"expect", c.expect}, {"outcome", outcome},
                {"motions", motions}, {"arrivals", arrivals}, {"why", why},
                {"pass", c.expect == "report" ? Json(nullptr) : Json(pass)},
                {"camera_unhealthy_spells", j["camera_unhealthy"].size()}};
    if (j.contains("error_mm")) row["error_mm"] = j["error_mm"];
    if (j.contains("confirmed_target_error_mm")) row["target_error_mm"] = j["confirmed_target_error_mm"];
    for (const Json& s : j["stops"])
      if (s["while_moving"].get<bool>() && s.contains("latency_ms")) {
        row["stop_latency_ms"] = s["latency_ms"];
        break;
      }
    rows.push_back(row);
    bar.Tick();
  }
  bar.Done();
  for (const Json& r : rows) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%-42s ", r["fault"].get<std::string>().c_str());
    std::cout << buf << (r["pass"].is_null() ? "report" : r["pass"].get<bool>() ? "PASS  " : "FAIL  ") << "  "
              << r["outcome"].get<std::string>() << (r["why"].get<std::string>().empty() ? "" : " — " + r["why"].get<std::string>())
              << (r.contains("error_mm") ? " (error " + std::to_string(r["error_mm"].get<double>()) + " mm)" : "") << "\n";
  }
  std::cout << passed << "/" << checked << " checked cases end in no motion or a stop with its cause\n";
  if (!a.json.empty()) {
    GPOS_RETURN_IF_ERROR(WriteJsonFile(a.json, Json{{"checked", checked}, {"passed", passed}, {"seed", a.seed}, {"cases", rows}}));
    std::cout << "wrote " << a.json << "\n";
  }
  return OkStatus();
}

}  // namespace

void AddBenchScenariosCommand(CLI::App* bench) {
  {
    auto* cmd = bench->add_subcommand("faults", "SAFETY.md's fault matrix on the twin and the simulated table: each fault "
                                                "must end in no motion or a stop with its cause");
    static FaultBenchArgs f;
    cmd->add_option("--seed", f.seed, "ok_hold scenario seed")->capture_default_str();
    cmd->add_option("--only", f.only, "run the cases whose name contains this");
    cmd->add_option("--json", f.json, "write the results here");
    cmd->add_option("--out", f.out, "per-case audit logs and summaries")->capture_default_str();
    cmd->add_option("--models", f.models, "folder with manifest.json and the models")->capture_default_str();
    cmd->add_option("--threads", f.threads, "backend threads per network")->capture_default_str();
    cmd->footer("About 30 s per case on 2 cores.\nExample:\n  gpos bench faults --json runs/bench_faults.json\n"
                "  gpos bench faults --only table");
    cmd->callback([] {
      Status s = RunBenchFaults(f);
      if (!s.ok()) Fail(s);
    });
  }
  auto* cmd = bench->add_subcommand("scenarios",
                                    "Seeded twin scenarios through the whole system (pipeline, workflow, gate, simulated table "
                                    "over Modbus): motions, target error at the isocentre, stop latency");
  static ScenarioBenchArgs a;
  cmd->add_option("--positive", a.positive, "runs of scenarios that must move once")->capture_default_str();
  cmd->add_option("--negative", a.negative, "runs of scenarios that must not move")->capture_default_str();
  cmd->add_option("--stop-probes", a.probes, "positive runs interrupted mid-motion (operator stop / enable lost)")
      ->capture_default_str();
  cmd->add_option("--seed", a.seed, "first seed")->capture_default_str();
  cmd->add_option("--scenarios", a.scenarios,
                  "only these scenarios, comma-separated (default: every positive and negative one), e.g. patient_ok")
      ->delimiter(',');
  cmd->add_option("--enable", a.enable, "motion enable: hold | trigger")->capture_default_str();
  cmd->add_option("--json", a.json, "write the results here");
  cmd->add_option("--out", a.out, "per-run audit logs and summaries")->capture_default_str();
  cmd->add_option("--models", a.models, "folder with manifest.json and the models")->capture_default_str();
  cmd->add_option("--threads", a.threads, "backend threads per network")->capture_default_str();
  AddHandPathFlags(cmd, &a.hand_path, /*with_tracking=*/true);
  cmd->footer(
      "A positive run renders ~25-40 s of scenario (the hold-to-run motion): ~2-3 min each on 2 cores.\n"
      "Examples:\n  gpos bench scenarios --positive 4 --negative 6 --seed 1 --json runs/bench_scenarios.json\n"
      "  gpos bench scenarios --positive 0 --negative 50 --stop-probes 0 --scenarios patient_ok --seed 1000 \\\n"
      "      --json runs/bench_patient_ok.json   # SAFETY's patient-OK runs only (the probes are ok_hold)");
  cmd->callback([] {
    Status s = RunBenchScenarios(a);
    if (!s.ok()) Fail(s);
  });
}

}  // namespace gpos::cli
