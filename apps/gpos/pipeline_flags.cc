#include "apps/gpos/pipeline_flags.h"

#include <string>

namespace gpos::cli {
namespace {
// CLI11 prints a negatable flag as "--x,--no-x{false}" (the value --no-x gives), not its default.
std::string OnOff(bool on) { return on ? " [default: on]" : " [default: off]"; }
}  // namespace

void AddHandPathFlags(CLI::App* cmd, pipeline::PipelineOptions* p, bool with_tracking) {
  cmd->add_flag("--refine-crops,!--no-refine-crops", p->refine_crops,
                std::string("crop each hand again from its landmarks and rerun the hand models (pipeline.h)") +
                    OnOff(p->refine_crops));
  cmd->add_flag("--dual-crops,!--no-dual-crops", p->dual_crops,
                std::string("score each hand on both its detector crop and its landmark-refined crop: OK only when "
                            "both say so, a second operator when either does (pipeline.h)") +
                    OnOff(p->dual_crops));
  cmd->add_option_function<std::string>(
         "--dual-keypoints",
         [p](const std::string& name) { p->dual_keypoints = *pipeline::ParseDualKeypoints(name); },
         "with --dual-crops, the keypoints, ring and target of a hand scored on both crops: refined (the "
         "refined crop's), detector (the detector crop's) or mean (of the two; pipeline.h)")
      ->check(CLI::IsMember({"refined", "detector", "mean"}))
      ->type_name("NAME")
      ->default_str(pipeline::DualKeypointsName(p->dual_keypoints));
  cmd->add_option("--dedup-iou", p->dedup_min_iou,
                  "two technician hands whose landmark boxes overlap by this IoU are one hand (0: off; pipeline.h)")
      ->capture_default_str();
  cmd->add_option("--patient-hands", p->max_patient_hands,
                  "patient-marked hands through the hand models in a frame where a technician shows the OK, so a second OK "
                  "hand the patient rule mislabels is still seen (SAFETY 7; 0: off; pipeline.h)")
      ->capture_default_str();
  if (!with_tracking) return;
  cmd->add_flag("--track-crops,!--no-track-crops", p->track_crops,
                std::string("crop a hand seen in the previous frame from its keypoints there (pipeline.h)") +
                    OnOff(p->track_crops));
  cmd->add_option("--continue-threshold", p->continue_threshold,
                  "a technician hand the detector scores this much (under its threshold) still continues an "
                  "established track (0: off; pipeline.h)")
      ->capture_default_str();
  cmd->add_flag("--held-crops,!--no-held-crops", p->held_crops,
                std::string("hold-to-run: the confirming hand, missed by the detector during the warning and the "
                            "motion, is cropped from its last keypoints (pipeline.h)") +
                    OnOff(p->held_crops));
}

void CopyHandPathOptions(const pipeline::PipelineOptions& from, pipeline::PipelineOptions* to) {
  to->refine_crops = from.refine_crops;
  to->dual_crops = from.dual_crops;
  to->dual_keypoints = from.dual_keypoints;
  to->dedup_min_iou = from.dedup_min_iou;
  to->max_patient_hands = from.max_patient_hands;
  to->track_crops = from.track_crops;
  to->continue_threshold = from.continue_threshold;
  to->held_crops = from.held_crops;
}

Json HandPathOptionsJson(const pipeline::PipelineOptions& p, bool with_tracking) {
  Json j{{"refine_crops", p.refine_crops},
         {"dual_crops", p.dual_crops},
         {"dual_keypoints", pipeline::DualKeypointsName(p.dual_keypoints)},
         {"dedup_min_iou", p.dedup_min_iou},
         {"max_patient_hands", p.max_patient_hands}};
  if (with_tracking) {
    j["track_crops"] = p.track_crops;
    j["continue_threshold"] = p.continue_threshold;
    j["held_crops"] = p.held_crops;
  }
  return j;
}

}  // namespace gpos::cli
