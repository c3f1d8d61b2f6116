// gpos/workflow/confirmation.cc: the confirmation state machine on injected time.
#include "gpos/workflow/confirmation.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace gpos::workflow {
namespace {

int64_t ToMicros(double s) { return std::llround(s * 1e6); }

Json VecJson(const Vec3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json HandEvidence(const HandCandidate& h, FrameId frame) {
  Json j{{"frame", frame},
         {"track", h.track_id},
         {"technician", h.technician},
         {"ok", h.ok},
         {"ok_score", h.ok_score},
         {"target_from_depth", h.target_from_depth},
         {"depth_valid_fraction", h.depth_valid_fraction}};
  // Dual-crop scoring: the other crop's score, where it differs (HandCandidate::second_ok_score).
  if (std::isfinite(h.second_ok_score) && h.second_ok_score != h.ok_score) j["second_ok_score"] = h.second_ok_score;
  j["target_scanner_mm"] = h.target_scanner_mm ? VecJson(*h.target_scanner_mm) : Json();
  j["hand_height_mm"] = h.hand_height_mm ? Json(*h.hand_height_mm) : Json();
  return j;
}

// Adds the keys of b to a (a must be an object or null).
Json Merge(Json a, const Json& b) {
  if (!a.is_object()) a = Json::object();
  if (b.is_object())
    for (auto it = b.begin(); it != b.end(); ++it) a[it.key()] = it.value();
  return a;
}

// Component-wise median of v[begin, end); not empty.
Vec3d Median(const std::vector<Vec3d>& v, size_t begin, size_t end) {
  Vec3d m;
  std::vector<double> c;
  c.reserve(end - begin);
  for (int k = 0; k < 3; ++k) {
    c.clear();
    for (size_t i = begin; i < end; ++i) c.push_back(v[i][k]);
    std::sort(c.begin(), c.end());
    const size_t n = c.size();
    m[k] = n % 2 ? c[n / 2] : 0.5 * (c[n / 2 - 1] + c[n / 2]);
  }
  return m;
}

}  // namespace

DwellSpread MeasureDwell(const std::vector<Vec3d>& targets, double quantile, int recent) {
  DwellSpread r;
  const size_t n = targets.size();
  if (n == 0) return r;
  r.centre = Median(targets, 0, n);
  std::vector<double> dist;
  dist.reserve(n);
  for (const Vec3d& t : targets) dist.push_back((t - r.centre).norm());
  std::sort(dist.begin(), dist.end());
  const double q = std::clamp(quantile, 0.0, 1.0);
  r.spread_mm = dist[static_cast<size_t>(std::floor(q * static_cast<double>(n - 1)))];
  auto drift = [&](size_t b, size_t e) { r.drift_mm = std::max(r.drift_mm, (Median(targets, b, e) - r.centre).norm()); };
  const size_t k = std::min(n, static_cast<size_t>(std::max(recent, 1)));
  if (n >= 3 * k) {  // thirds of at least `recent` samples: one glitch is not a third's median
    const size_t third = n / 3;
    drift(0, third);
    drift(third, n - third);
    drift(n - third, n);
  }
  drift(n - k, n);
  return r;
}

const char* EnableModeName(EnableMode m) { return m == EnableMode::kHold ? "hold" : "trigger"; }

StatusOr<EnableMode> ParseEnableMode(const std::string& s) {
  if (s == "hold") return EnableMode::kHold;
  if (s == "trigger") return EnableMode::kTrigger;
  return InvalidArgumentError("motion enable mode must be 'hold' or 'trigger', got '" + s + "'");
}

const char* StateName(State s) {
  switch (s) {
    case State::kIdle:
      return "idle";
    case State::kPending:
      return "pending";
    case State::kConfirmed:
      return "confirmed";
    case State::kWarning:
      return "warning";
    case State::kMoving:
      return "moving";
    case State::kDone:
      return "done";
    case State::kCancelled:
      return "cancelled";
    case State::kFault:
      return "fault";
  }
  return "fault";
}

const char* DecisionKindName(Decision::Kind k) {
  switch (k) {
    case Decision::Kind::kNone:
      return "none";
    case Decision::Kind::kStartMotion:
      return "start_motion";
    case Decision::Kind::kStop:
      return "stop";
  }
  return "stop";
}

bool Decision::has_event(const std::string& kind) const {
  return std::any_of(events.begin(), events.end(),
                     [&](const WorkflowEvent& e) { return e.kind == kind; });
}

Status ConfirmationOptions::Validate() const {
  std::ostringstream os;
  auto finite = [](double v) { return std::isfinite(v); };
  if (!(finite(hold_s) && hold_s > 0 && hold_s <= 60))
    os << "hold_s must be in (0, 60], got " << hold_s;
  else if (max_gap_frames < 0 || max_gap_frames > 30)
    os << "max_gap_frames must be in [0, 30], got " << max_gap_frames;
  else if (!(min_ok_fraction >= 0 && min_ok_fraction <= 1))
    os << "min_ok_fraction must be in [0, 1], got " << min_ok_fraction;
  else if (!(min_sample_fraction >= 0 && min_sample_fraction <= 1))
    os << "min_sample_fraction must be in [0, 1], got " << min_sample_fraction;
  else if (max_depth_gap_frames < max_gap_frames || max_depth_gap_frames > 30)
    os << "max_depth_gap_frames must be in [max_gap_frames = " << max_gap_frames << ", 30], got "
       << max_depth_gap_frames;
  else if (!(finite(max_spread_mm) && max_spread_mm > 0))
    os << "max_spread_mm must be finite and > 0, got " << max_spread_mm;
  else if (!(spread_quantile > 0 && spread_quantile <= 1))
    os << "spread_quantile must be in (0, 1], got " << spread_quantile;
  else if (!(finite(max_drift_mm) && max_drift_mm > 0))
    os << "max_drift_mm must be finite and > 0, got " << max_drift_mm;
  else if (drift_recent_samples < 1 || drift_recent_samples > 30)
    os << "drift_recent_samples must be in [1, 30], got " << drift_recent_samples;
  else if (!(ok_threshold > 0 && ok_threshold <= 1))
    os << "ok_threshold must be in (0, 1], got " << ok_threshold;
  else if (!(finite(min_hand_height_mm) && min_hand_height_mm >= 0))
    os << "min_hand_height_mm must be finite and >= 0, got " << min_hand_height_mm;
  else if (!(min_depth_valid_fraction >= 0 && min_depth_valid_fraction <= 1))
    os << "min_depth_valid_fraction must be in [0, 1], got " << min_depth_valid_fraction;
  else if (!(finite(warning_s) && warning_s >= 1.0))
    os << "warning_s must be finite and >= 1.0 (SAFETY.md rule 13), got " << warning_s;
  else if (!(finite(rearm_clear_s) && rearm_clear_s >= 0))
    os << "rearm_clear_s must be finite and >= 0, got " << rearm_clear_s;
  else if (!(finite(raised_patient_max_height_mm) && raised_patient_max_height_mm > min_hand_height_mm))
    os << "raised_patient_max_height_mm must be finite and > min_hand_height_mm = " << min_hand_height_mm
       << ", got " << raised_patient_max_height_mm;
  else if (!(finite(operator_clear_s) && operator_clear_s >= 0 && operator_clear_s <= 10))
    os << "operator_clear_s must be in [0, 10], got " << operator_clear_s;
  else if (!(weak_second_ok_threshold >= 0 && weak_second_ok_threshold < ok_threshold))
    os << "weak_second_ok_threshold must be in [0, ok_threshold = " << ok_threshold << "), got "
       << weak_second_ok_threshold;
  else if (weak_second_ok_frames < 1 || weak_second_ok_frames > 300)
    os << "weak_second_ok_frames must be in [1, 300], got " << weak_second_ok_frames;
  else if (!(weak_second_ok_fraction > 0 && weak_second_ok_fraction <= 1))
    os << "weak_second_ok_fraction must be in (0, 1], got " << weak_second_ok_fraction;
  else if (!(finite(max_frame_age_s) && max_frame_age_s > 0))
    os << "max_frame_age_s must be finite and > 0, got " << max_frame_age_s;
  else if (!(enable_ok_threshold > 0 && enable_ok_threshold <= ok_threshold))
    os << "enable_ok_threshold must be in (0, ok_threshold = " << ok_threshold << "], got " << enable_ok_threshold;
  else if (!(enable_max_gap_s > 0 && enable_max_gap_s <= 0.2))
    os << "enable_max_gap_s must be in (0, 0.2] (SAFETY.md rule 14: stop <= 250 ms), got " << enable_max_gap_s;
  else
    return OkStatus();
  return InvalidArgumentError("ConfirmationOptions: " + os.str());
}

Json ConfirmationOptions::ToJson() const {
  return Json{{"hold_s", hold_s},
              {"max_gap_frames", max_gap_frames},
              {"score_dips_are_gaps", score_dips_are_gaps},
              {"depth_dropouts_are_gaps", depth_dropouts_are_gaps},
              {"flat_frames_are_gaps", flat_frames_are_gaps},
              {"min_ok_fraction", min_ok_fraction},
              {"min_sample_fraction", min_sample_fraction},
              {"max_depth_gap_frames", max_depth_gap_frames},
              {"max_spread_mm", max_spread_mm},
              {"spread_quantile", spread_quantile},
              {"max_drift_mm", max_drift_mm},
              {"drift_recent_samples", drift_recent_samples},
              {"ok_threshold", ok_threshold},
              {"min_hand_height_mm", min_hand_height_mm},
              {"min_depth_valid_fraction", min_depth_valid_fraction},
              {"warning_s", warning_s},
              {"rearm_clear_s", rearm_clear_s},
              {"max_frame_age_s", max_frame_age_s},
              {"enable", EnableModeName(enable)},
              {"enable_ok_threshold", enable_ok_threshold},
              {"enable_max_gap_s", enable_max_gap_s},
              {"raised_patient_ok_is_operator", raised_patient_ok_is_operator},
              {"raised_patient_max_height_mm", raised_patient_max_height_mm},
              {"operator_clear_s", operator_clear_s},
              {"require_patient_seen", require_patient_seen},
              {"weak_second_ok_threshold", weak_second_ok_threshold},
              {"weak_second_ok_frames", weak_second_ok_frames},
              {"weak_second_ok_fraction", weak_second_ok_fraction}};
}

Json MotionRequest::ToJson() const {
  return Json{{"target_scanner_mm", VecJson(target_scanner_mm)},
              {"track", track_id},
              {"dwell_s", dwell_s},
              {"spread_mm", spread_mm},
              {"drift_mm", drift_mm},
              {"confirmed_at_us", confirmed_at.us},
              {"frame", frame},
              {"samples", samples},
              {"dwell_frames", dwell_frames}};
}

StatusOr<ConfirmationMachine> ConfirmationMachine::Create(const ConfirmationOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  return ConfirmationMachine(options);
}

ConfirmationMachine::ConfirmationMachine(const ConfirmationOptions& options)
    : options_(options),
      hold_us_(ToMicros(options.hold_s)),
      warning_us_(ToMicros(options.warning_s)),
      rearm_us_(ToMicros(options.rearm_clear_s)),
      max_frame_age_us_(ToMicros(options.max_frame_age_s)),
      operator_clear_us_(ToMicros(options.operator_clear_s)) {}

void ConfirmationMachine::AddSink(EventSink* sink) {
  if (sink) sinks_.push_back(sink);
}

std::optional<int64_t> ConfirmationMachine::track() const {
  if (state_ == State::kPending) return dwell_track_;
  if (request_) return request_->track_id;
  return std::nullopt;
}

bool ConfirmationMachine::IsOk(const HandCandidate& h) const {
  return h.ok && std::isfinite(h.ok_score) && h.ok_score >= options_.ok_threshold;
}

double ConfirmationMachine::SecondScore(const HandCandidate& h) {
  if (!std::isfinite(h.second_ok_score)) return h.ok_score;
  return std::isfinite(h.ok_score) ? std::max(h.ok_score, h.second_ok_score) : h.second_ok_score;
}

std::string ConfirmationMachine::Ineligibility(const HandCandidate& h, bool* depth_dropout) const {
  bool dropout_ignored;
  bool& dropout = depth_dropout ? *depth_dropout : dropout_ignored;
  dropout = true;
  if (!h.target_scanner_mm) return "no target";
  dropout = false;
  if (!h.target_from_depth) return "plane fallback target";
  if (!h.target_scanner_mm->allFinite()) return "target not finite";
  dropout = true;
  if (!(h.depth_valid_fraction >= options_.min_depth_valid_fraction)) return "depth invalid";
  if (!h.hand_height_mm || !std::isfinite(*h.hand_height_mm)) return "hand height unknown";
  dropout = false;
  if (*h.hand_height_mm < options_.min_hand_height_mm) return "flat hand";
  return "";
}

void ConfirmationMachine::Emit(Decision& d, Timestamp t, const std::string& kind,
                               const std::string& reason, Json evidence) {
  d.events.push_back(WorkflowEvent{t, kind, reason, std::move(evidence), StateName(state_)});
}

Decision ConfirmationMachine::Finish(Decision d) {
  for (const WorkflowEvent& e : d.events)
    for (EventSink* s : sinks_) s->OnEvent(e);
  return d;
}

void ConfirmationMachine::Refuse(Decision& d, Timestamp t, const std::string& reason,
                                 Json evidence) {
  if (reason == last_refusal_) return;
  last_refusal_ = reason;
  Emit(d, t, "refused", reason, std::move(evidence));
}

DwellSpread ConfirmationMachine::Measure() const {
  std::vector<Vec3d> v;
  v.reserve(samples_.size());
  for (const Sample& s : samples_) v.push_back(s.target_mm);
  return MeasureDwell(v, options_.spread_quantile, options_.drift_recent_samples);
}

Json ConfirmationMachine::DwellEvidence(Timestamp t) const {
  const DwellSpread m = Measure();
  Json j{{"track", dwell_track_},
         {"dwell_s", SecondsBetween(dwell_since_, t)},
         {"samples", samples_.size()},
         {"spread_mm", m.spread_mm},
         {"drift_mm", m.drift_mm}};
  if (!samples_.empty()) j["median_target_scanner_mm"] = VecJson(m.centre);
  return j;
}

bool ConfirmationMachine::RaisedPatientHand(const HandCandidate& h) const {
  return options_.raised_patient_ok_is_operator && !h.technician && h.hand_height_mm &&
         std::isfinite(*h.hand_height_mm) && *h.hand_height_mm >= options_.min_hand_height_mm &&
         *h.hand_height_mm <= options_.raised_patient_max_height_mm;
}

bool ConfirmationMachine::GapTolerated(FrameId frame) const {
  return frame - last_seen_frame_ <= options_.max_gap_frames && frame - last_ok_frame_ <= options_.max_depth_gap_frames;
}

bool ConfirmationMachine::SecondOperator(const std::vector<const HandCandidate*>& ok_hands) const {
  return !ok_hands.empty() &&
         (ok_hands.size() + second_crop_ok_.size() + raised_patient_ok_.size() >= 2 || weak_second_);
}

Json ConfirmationMachine::OperatorsEvidence(FrameId frame,
                                            const std::vector<const HandCandidate*>& ok_hands) const {
  Json tracks = Json::array();
  for (const HandCandidate* h : ok_hands) tracks.push_back(h->track_id);
  Json j{{"frame", frame}, {"tracks", tracks}};
  if (!raised_patient_ok_.empty()) j["patient_marked"] = raised_patient_ok_;
  if (!second_crop_ok_.empty()) j["second_score"] = second_crop_ok_;
  if (weak_second_) {
    const int64_t n = std::count(weak_second_history_.begin(), weak_second_history_.end(), true);
    j["weak_second"] = Json{{"tracks", weak_second_tracks_},
                            {"frames", n},
                            {"of_frames", weak_second_history_.size()}};
  }
  return j;
}

// ---- the dwell ----------------------------------------------------------------------------------

void ConfirmationMachine::TryStart(Decision& d, const WorkflowObservation& obs,
                                   const std::vector<const HandCandidate*>& ok_hands,
                                   bool patient_ok) {
  if (ok_hands.empty()) {
    if (patient_ok)
      Refuse(d, obs.t, "patient hand", Json{{"frame", obs.frame}});
    else
      last_refusal_.clear();
    return;
  }
  if (options_.require_patient_seen && !obs.patient_seen) {
    Refuse(d, obs.t, "patient not seen", OperatorsEvidence(obs.frame, ok_hands));
    return;
  }
  if (SecondOperator(ok_hands)) {
    Refuse(d, obs.t, "one operator only", OperatorsEvidence(obs.frame, ok_hands));
    return;
  }
  if (last_second_ok_ && obs.t.us - last_second_ok_->us < operator_clear_us_) {
    Json ev = OperatorsEvidence(obs.frame, ok_hands);
    ev["second_ok_s_ago"] = SecondsBetween(*last_second_ok_, obs.t);
    Refuse(d, obs.t, "one operator only", std::move(ev));
    return;
  }
  const HandCandidate& h = *ok_hands.front();
  const std::string why = Ineligibility(h);
  if (!why.empty()) {
    Refuse(d, obs.t, why, HandEvidence(h, obs.frame));
    return;
  }
  StartDwell(d, obs, h);
}

void ConfirmationMachine::StartDwell(Decision& d, const WorkflowObservation& obs,
                                     const HandCandidate& h) {
  state_ = State::kPending;
  dwell_track_ = h.track_id;
  dwell_since_ = obs.t;
  last_ok_frame_ = obs.frame;
  last_seen_frame_ = obs.frame;
  seen_frames_ = 1;
  samples_.assign(1, Sample{obs.t, obs.frame, *h.target_scanner_mm, h.ok_score});
  last_refusal_.clear();
  Emit(d, obs.t, "pending", "",
       Merge(HandEvidence(h, obs.frame), Json{{"hold_s", options_.hold_s}}));
}

void ConfirmationMachine::CancelDwell(Decision& d, Timestamp t, const std::string& reason,
                                      const Json& evidence) {
  Json ev = Merge(DwellEvidence(t), evidence);
  state_ = State::kIdle;
  samples_.clear();
  last_refusal_ = reason;  // a refusal for the same reason in the same call would repeat it
  Emit(d, t, "cancelled", reason, std::move(ev));
}

void ConfirmationMachine::ContinueDwell(Decision& d, const WorkflowObservation& obs,
                                        const std::vector<const HandCandidate*>& ok_hands,
                                        bool patient_ok) {
  const Json frame_ev{{"frame", obs.frame}};
  if (SecondOperator(ok_hands)) {
    CancelDwell(d, obs.t, "one operator only", OperatorsEvidence(obs.frame, ok_hands));
    return;
  }
  if (options_.require_patient_seen && !obs.patient_seen) {
    // Whose hands are whose is unknown in this frame: a frame without the OK (and another track's
    // OK in it ends the dwell, as it would as an interruption).
    const FrameId without = obs.frame - last_seen_frame_;  // this frame included
    bool other_ok = false;
    for (const HandCandidate* h : ok_hands) other_ok = other_ok || h->track_id != dwell_track_;
    if (other_ok || !GapTolerated(obs.frame))
      CancelDwell(d, obs.t, "patient not seen", Merge(frame_ev, Json{{"frames_without_ok", without}}));
    return;
  }
  const HandCandidate* mine = nullptr;
  for (const HandCandidate& h : obs.hands)
    if (h.track_id == dwell_track_) {
      mine = &h;
      break;
    }
  if (mine && !(mine->technician && IsOk(*mine))) {
    // A frame without the OK from the dwell's track: tolerated like a missed frame when scores
    // may dip (finite, still a technician), else the dwell ends here.
    const FrameId without = obs.frame - last_seen_frame_;  // this frame included
    if (options_.score_dips_are_gaps && mine->technician && std::isfinite(mine->ok_score) && GapTolerated(obs.frame)) {
      if (ok_hands.empty()) return;  // tolerated
      // Another hand shows the OK while this one dips: a change of track, as when it is absent.
      CancelDwell(d, obs.t, "interrupted",
                  Merge(frame_ev, Json{{"cause", "track"}, {"new_track", ok_hands[0]->track_id}}));
      TryStart(d, obs, ok_hands, patient_ok);
      return;
    }
    CancelDwell(d, obs.t, "withdrawn",
                Merge(HandEvidence(*mine, obs.frame), Json{{"cause", "score"}, {"frames_without_ok", without}}));
    TryStart(d, obs, ok_hands, patient_ok);
    return;
  }
  if (!mine) {
    if (!ok_hands.empty()) {
      CancelDwell(d, obs.t, "interrupted",
                  Merge(frame_ev, Json{{"cause", "track"}, {"new_track", ok_hands[0]->track_id}}));
      TryStart(d, obs, ok_hands, patient_ok);
      return;
    }
    const FrameId missed = obs.frame - last_seen_frame_;
    if (!GapTolerated(obs.frame))
      CancelDwell(d, obs.t, "withdrawn",
                  Merge(frame_ev, Json{{"cause", "gap"}, {"missed_frames", missed}}));
    return;  // else a tolerated gap
  }
  // The track shows the OK in this frame: frames dropped since it was last seen are frames
  // without it.
  const FrameId missed = obs.frame - last_seen_frame_ - 1;
  if (missed > options_.max_gap_frames) {
    CancelDwell(d, obs.t, "withdrawn",
                Merge(frame_ev, Json{{"cause", "gap"}, {"missed_frames", missed}}));
    TryStart(d, obs, ok_hands, patient_ok);
    return;
  }
  bool dropout = false;
  const std::string why = Ineligibility(*mine, &dropout);
  if (!why.empty()) {
    const bool gap = (options_.depth_dropouts_are_gaps && dropout) ||
                     (options_.flat_frames_are_gaps && why == "flat hand");
    if (gap && obs.frame - last_ok_frame_ <= options_.max_depth_gap_frames) {
      last_seen_frame_ = obs.frame;
      ++seen_frames_;
      return;  // no sample from this frame; the OK is still there
    }
    CancelDwell(d, obs.t, why, HandEvidence(*mine, obs.frame));
    TryStart(d, obs, ok_hands, patient_ok);
    return;
  }
  if (obs.frame - last_ok_frame_ - 1 > options_.max_depth_gap_frames) {  // dropped frames, then a sample
    CancelDwell(d, obs.t, "withdrawn",
                Merge(frame_ev, Json{{"cause", "gap"}, {"missed_frames", obs.frame - last_ok_frame_ - 1}}));
    TryStart(d, obs, ok_hands, patient_ok);
    return;
  }
  samples_.push_back(Sample{obs.t, obs.frame, *mine->target_scanner_mm, mine->ok_score});
  const DwellSpread m = Measure();
  if (m.spread_mm > options_.max_spread_mm || m.drift_mm > options_.max_drift_mm) {
    CancelDwell(d, obs.t, "hold still",
                Merge(frame_ev, Json{{"max_spread_mm", options_.max_spread_mm},
                                     {"max_drift_mm", options_.max_drift_mm},
                                     {"cause", m.spread_mm > options_.max_spread_mm ? "spread" : "drift"}}));
    TryStart(d, obs, ok_hands, patient_ok);  // a new dwell from this frame
    return;
  }
  last_ok_frame_ = obs.frame;
  last_seen_frame_ = obs.frame;
  ++seen_frames_;
  if (obs.t.us - dwell_since_.us >= hold_us_) {
    const int64_t frames = DwellFrames(obs);
    const double fraction = static_cast<double>(seen_frames_) / static_cast<double>(frames);
    const double sample_fraction = static_cast<double>(samples_.size()) / static_cast<double>(frames);
    if (fraction < options_.min_ok_fraction || sample_fraction < options_.min_sample_fraction) {
      CancelDwell(d, obs.t, "withdrawn",
                  Merge(frame_ev, Json{{"cause", "ok fraction"}, {"ok_frames", seen_frames_},
                                       {"sample_frames", samples_.size()}, {"dwell_frames", frames},
                                       {"min_ok_fraction", options_.min_ok_fraction},
                                       {"min_sample_fraction", options_.min_sample_fraction}}));
      TryStart(d, obs, ok_hands, patient_ok);
      return;
    }
    Confirm(d, obs, m);
  }
}

void ConfirmationMachine::Confirm(Decision& d, const WorkflowObservation& obs, const DwellSpread& m) {
  MotionRequest r;
  r.target_scanner_mm = m.centre;
  r.track_id = dwell_track_;
  r.dwell_s = SecondsBetween(dwell_since_, obs.t);
  r.spread_mm = m.spread_mm;
  r.drift_mm = m.drift_mm;
  r.confirmed_at = obs.t;
  r.frame = obs.frame;
  r.samples = static_cast<int>(samples_.size());
  r.dwell_frames = static_cast<int>(DwellFrames(obs));
  double min_score = 1.0;
  for (const Sample& s : samples_) min_score = std::min(min_score, s.ok_score);
  request_ = r;
  state_ = State::kConfirmed;
  Emit(d, obs.t, "confirmed", "",
       Merge(r.ToJson(),
             Json{{"first_frame", samples_.front().frame}, {"min_ok_score", min_score}}));
  samples_.clear();
  state_ = State::kWarning;
  warning_since_ = obs.t;
  start_sent_ = false;
  last_enable_frame_ = obs.frame;
  last_enable_t_ = obs.t;
  Emit(d, obs.t, "warning", "",
       Json{{"warning_s", options_.warning_s}, {"enable", EnableModeName(options_.enable)}});
}

// ---- after confirmation ------------------------------------------------------------------------

void ConfirmationMachine::StopRequest(Decision& d, Timestamp t, State to, const std::string& reason,
                                      const Json& evidence) {
  if (d.kind != Decision::Kind::kStop) {
    d.kind = Decision::Kind::kStop;
    d.request.reset();
    d.reason = reason;
  }
  const State from = state_;
  if (from != State::kFault) state_ = to;
  samples_.clear();
  Json ev = Merge(Json{{"from", StateName(from)}}, evidence);
  if (request_) ev["request"] = request_->ToJson();
  Emit(d, t, "stop", reason, ev);
  if (from != State::kFault || to == State::kFault)
    Emit(d, t, state_ == State::kFault ? "fault" : "cancelled", reason, ev);
}

void ConfirmationMachine::MaybeStartMotion(Decision& d, Timestamp t) {
  if (state_ != State::kWarning || start_sent_ || !request_) return;
  if (t.us - warning_since_.us < warning_us_) return;
  start_sent_ = true;
  d.kind = Decision::Kind::kStartMotion;
  d.request = request_;
  Emit(d, t, "start_motion", "",
       Merge(request_->ToJson(), Json{{"warning_s", SecondsBetween(warning_since_, t)}}));
}

// ---- inputs -------------------------------------------------------------------------------------

Decision ConfirmationMachine::Observe(const WorkflowObservation& obs) {
  Decision d;
  std::string bad;
  if (last_frame_ && obs.frame <= *last_frame_)
    bad = "frame id not increasing";
  else if (last_frame_t_ && obs.t <= *last_frame_t_)
    bad = "timestamp not increasing";
  else if (!obs.camera_healthy)
    bad = "camera unhealthy";
  // Always follow the stream, so that one bad frame (a camera restart) is not bad forever.
  last_frame_ = obs.frame;
  last_frame_t_ = obs.t;
  if (!bad.empty()) {
    clear_since_ = obs.t;  // blind: the hand may be up unseen
    const Json ev{{"frame", obs.frame}};
    if (state_ == State::kPending) {
      CancelDwell(d, obs.t, bad, ev);
    } else if (state_ == State::kWarning || state_ == State::kMoving) {
      StopRequest(d, obs.t, State::kCancelled, bad, ev);
    }
    return Finish(std::move(d));
  }
  last_good_frame_t_ = obs.t;

  std::vector<const HandCandidate*> ok_hands;  // technician hands showing OK
  bool patient_ok = false;
  raised_patient_ok_.clear();
  second_crop_ok_.clear();
  for (const HandCandidate& h : obs.hands) {
    const double second = SecondScore(h);
    if (!IsOk(h)) {
      // OK by its second score only (one crop of two): never an operator, but a second hand.
      if (!(std::isfinite(second) && second >= options_.ok_threshold)) continue;
      if (h.technician)
        second_crop_ok_.push_back(h.track_id);
      else if (RaisedPatientHand(h))
        raised_patient_ok_.push_back(h.track_id);
      continue;
    }
    if (h.technician) {
      ok_hands.push_back(&h);
    } else {
      patient_ok = true;
      if (RaisedPatientHand(h)) raised_patient_ok_.push_back(h.track_id);
    }
  }
  // A weak second OK (weak_second_ok_threshold), and whether it is sustained.
  weak_second_tracks_.clear();
  if (options_.weak_second_ok_threshold > 0 && ok_hands.size() == 1) {
    for (const HandCandidate& h : obs.hands) {
      const double second = SecondScore(h);
      if (&h == ok_hands.front() || !std::isfinite(second) || second < options_.weak_second_ok_threshold)
        continue;
      if (h.technician || RaisedPatientHand(h)) weak_second_tracks_.push_back(h.track_id);
    }
  }
  weak_second_history_.push_back(!weak_second_tracks_.empty());
  if (weak_second_history_.size() > static_cast<size_t>(options_.weak_second_ok_frames))
    weak_second_history_.erase(weak_second_history_.begin());
  const auto weak_frames = std::count(weak_second_history_.begin(), weak_second_history_.end(), true);
  weak_second_ = !weak_second_tracks_.empty() &&
                 weak_second_history_.size() == static_cast<size_t>(options_.weak_second_ok_frames) &&
                 static_cast<double>(weak_frames) >= options_.weak_second_ok_fraction * options_.weak_second_ok_frames;
  if (!ok_hands.empty()) clear_since_ = obs.t;
  if (SecondOperator(ok_hands)) last_second_ok_ = obs.t;
  const bool clear = ok_hands.empty() && obs.t.us - clear_since_.us >= rearm_us_;

  switch (state_) {
    case State::kIdle:
      if (!armed_) {
        if (clear) {
          armed_ = true;
          last_refusal_.clear();
          Emit(d, obs.t, "rearmed", "", Json{{"frame", obs.frame}});
        } else if (!ok_hands.empty()) {
          Refuse(d, obs.t, "lower the hand first", Json{{"frame", obs.frame}});
        }
        break;
      }
      TryStart(d, obs, ok_hands, patient_ok);
      break;
    case State::kPending:
      ContinueDwell(d, obs, ok_hands, patient_ok);
      break;
    case State::kWarning:
    case State::kMoving:
      if (options_.enable == EnableMode::kHold) {
        bool seen = false;
        const HandCandidate* track_hand = nullptr;  // the confirming track in this frame, if there
        for (const HandCandidate& h : obs.hands) {
          if (h.track_id == request_->track_id) track_hand = &h;
          seen = seen || (h.track_id == request_->track_id && h.technician &&
                          h.ok_score >= options_.enable_ok_threshold);
        }
        if (seen) {
          last_enable_frame_ = obs.frame;
          last_enable_t_ = obs.t;
        } else if (obs.t.us - last_enable_t_.us > std::llround(options_.enable_max_gap_s * 1e6)) {
          // Why, for the audit log: the track gone (not detected, or a new id) or its OK too low.
          const char* why = !track_hand               ? "confirming track not in the frame"
                            : !track_hand->technician ? "confirming track marked the patient's"
                                                      : "OK score under the enable threshold";
          StopRequest(d, obs.t, State::kCancelled, "enable lost",
                      Json{{"frame", obs.frame}, {"last_enable_frame", last_enable_frame_},
                           {"gap_s", SecondsBetween(last_enable_t_, obs.t)}, {"why", why},
                           {"track_ok_score", track_hand ? Json(track_hand->ok_score) : Json(nullptr)}});
          break;
        }
      }
      MaybeStartMotion(d, obs.t);
      break;
    case State::kDone:
      if (clear) {
        state_ = State::kIdle;
        armed_ = true;
        last_refusal_.clear();
        Emit(d, obs.t, "rearmed", "", Json{{"frame", obs.frame}});
      }
      break;
    case State::kConfirmed:  // transient: never seen between calls
    case State::kCancelled:  // latched
    case State::kFault:      // latched
      break;
  }
  return Finish(std::move(d));
}

Decision ConfirmationMachine::Tick(Timestamp t) {
  Decision d;
  if (last_tick_t_ && t < *last_tick_t_) return Finish(std::move(d));
  last_tick_t_ = t;
  const bool active =
      state_ == State::kPending || state_ == State::kWarning || state_ == State::kMoving;
  if (active && (!last_good_frame_t_ || t.us - last_good_frame_t_->us > max_frame_age_us_)) {
    Json ev{
        {"frame_age_s", last_good_frame_t_ ? Json(SecondsBetween(*last_good_frame_t_, t)) : Json()},
        {"max_frame_age_s", options_.max_frame_age_s}};
    if (state_ == State::kPending)
      CancelDwell(d, t, "camera stale", ev);
    else
      StopRequest(d, t, State::kCancelled, "camera stale", ev);
  }
  return Finish(std::move(d));
}

Decision ConfirmationMachine::MotionStarted(Timestamp t) {
  Decision d;
  if (state_ == State::kWarning && start_sent_) {
    state_ = State::kMoving;
    Emit(d, t, "moving", "", request_->ToJson());
  } else {
    StopRequest(d, t, State::kFault, "motion started without a request");
  }
  return Finish(std::move(d));
}

Decision ConfirmationMachine::MotionDone(Timestamp t) {
  Decision d;
  if (state_ == State::kMoving) {
    state_ = State::kDone;
    armed_ = false;
    clear_since_ = t;
    Emit(d, t, "done", "", request_->ToJson());
  } else if (state_ != State::kCancelled && state_ != State::kFault) {
    StopRequest(d, t, State::kFault, "motion done without a motion");
  }  // after a stop the table coming to rest is expected: nothing to do
  return Finish(std::move(d));
}

Decision ConfirmationMachine::MotionFault(Timestamp t, const std::string& reason) {
  Decision d;
  StopRequest(d, t, State::kFault, reason.empty() ? "motion fault" : reason);
  return Finish(std::move(d));
}

Decision ConfirmationMachine::Cancel(Timestamp t, const std::string& reason) {
  Decision d;
  StopRequest(d, t, State::kCancelled, reason.empty() ? "cancelled" : reason);
  return Finish(std::move(d));
}

Decision ConfirmationMachine::OperatorStop(Timestamp t) { return Cancel(t, "operator stop"); }

Decision ConfirmationMachine::Reset(Timestamp t, const std::string& reason) {
  Decision d;
  const State from = state_;
  if (from == State::kWarning || from == State::kMoving) {
    d.kind = Decision::Kind::kStop;
    d.reason = "reset";
    Emit(d, t, "stop", "reset", Json{{"from", StateName(from)}});
  }
  state_ = State::kIdle;
  armed_ = false;
  clear_since_ = t;
  request_.reset();
  samples_.clear();
  start_sent_ = false;
  last_refusal_.clear();
  Emit(d, t, "reset", reason.empty() ? "reset" : reason, Json{{"from", StateName(from)}});
  return Finish(std::move(d));
}

}  // namespace gpos::workflow
