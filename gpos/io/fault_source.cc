// gpos/io/fault_source.cc: camera and depth fault injection around any FrameSource.
#include "gpos/io/fault_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "gpos/core/parse.h"

namespace gpos::io {
namespace {

struct KindInfo {
  CameraFault kind;
  const char* name;
  const char* form;
};
constexpr KindInfo kKinds[] = {
    {CameraFault::kNone, "none", "none"},
    {CameraFault::kDropout, "dropout", "dropout@T[-END]"},
    {CameraFault::kFreeze, "freeze", "freeze@T[-END]"},
    {CameraFault::kDelay, "delay", "delay@T[-END]:200ms|1s"},
    {CameraFault::kRateDrop, "rate", "rate@T[-END]:5fps"},
    {CameraFault::kFrameLoss, "loss", "loss@T[-END]:30%"},
    {CameraFault::kTimeBack, "timeback", "timeback@T[-END][:500ms]"},
    {CameraFault::kTimeJump, "timejump", "timejump@T[-END]:2s"},
    {CameraFault::kDesync, "desync", "desync@T[-END]:66ms"},
    {CameraFault::kDepthHoles, "holes", "holes@T[-END][:30%]"},
    {CameraFault::kDepthNoise, "noise", "noise@T[-END]:5x"},
    {CameraFault::kDepthBias, "bias", "bias@T[-END]:3%"},
};

int64_t ToUs(double s) { return static_cast<int64_t>(std::llround(s * 1e6)); }

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// "200ms" / "1s" / "0.5s" -> seconds (the unit is required).
std::optional<double> ParseDuration(const std::string& s) {
  return EndsWith(s, "s") ? ParseSeconds(s) : std::nullopt;
}

std::optional<double> ParseWithSuffix(const std::string& s, const std::string& suffix,
                                      double scale) {
  if (!EndsWith(s, suffix)) return std::nullopt;
  auto v = ParseFiniteNumber(s.substr(0, s.size() - suffix.size()));
  if (!v) return std::nullopt;
  return *v * scale;
}

std::string Duration(double s) { return s < 1.0 ? Num(s * 1e3) + "ms" : Num(s) + "s"; }

Status SpecError(const std::string& spec, const std::string& problem) {
  return InvalidArgumentError("fault spec \"" + spec + "\": " + problem +
                              "; valid forms: " + FaultSpecForms());
}

uint64_t SplitMix(uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

uint64_t FrameSeed(uint64_t seed, FrameId id, uint64_t salt) {
  return SplitMix(SplitMix(seed ^ salt) ^ static_cast<uint64_t>(id));
}

// Ring centres ([x, y] px) the truth JSON knows: "center_px" and hands[i]."ring_center_px".
std::vector<cv::Point> RingCentres(const std::optional<Json>& truth) {
  std::vector<cv::Point> out;
  if (!truth || !truth->is_object()) return out;
  auto add = [&](const Json& v) {
    if (v.is_array() && v.size() >= 2 && v[0].is_number() && v[1].is_number()) {
      const double x = v[0].get<double>(), y = v[1].get<double>();
      if (std::isfinite(x) && std::isfinite(y) && std::abs(x) < 1e6 && std::abs(y) < 1e6)
        out.emplace_back(static_cast<int>(std::floor(x)), static_cast<int>(std::floor(y)));
    }
  };
  if (truth->contains("center_px")) add((*truth)["center_px"]);
  if (truth->contains("hands") && (*truth)["hands"].is_array())
    for (const Json& h : (*truth)["hands"])
      if (h.is_object() && h.contains("ring_center_px")) add(h["ring_center_px"]);
  return out;
}

}  // namespace

const char* CameraFaultName(CameraFault k) {
  for (const KindInfo& i : kKinds)
    if (i.kind == k) return i.name;
  return "?";
}

std::string FaultSpecForms() {
  std::string out;
  for (const KindInfo& i : kKinds) {
    if (!out.empty()) out += ", ";
    out += i.form;
  }
  return out + " (T, END: scenario seconds)";
}

// What is wrong with the spec's numbers, "" when nothing.
static std::string SpecProblem(const FaultSpec& f) {
  if (f.kind == CameraFault::kNone) return "";
  if (!(std::isfinite(f.start_s) && f.start_s >= 0))
    return "the start must be >= 0 s, got " + Num(f.start_s);
  if (!(f.end_s > f.start_s)) return "the end must be after the start, got " + Num(f.end_s);
  const double a = f.amount;
  auto bad = [&](const std::string& what) { return what + ", got " + Num(a); };
  switch (f.kind) {
    case CameraFault::kDelay:
    case CameraFault::kTimeBack:
    case CameraFault::kTimeJump:
    case CameraFault::kDesync:
      if (!(a > 0 && a <= 3600)) return bad("the duration must be in (0, 3600] s");
      break;
    case CameraFault::kRateDrop:
      if (!(a > 0 && a <= 1000)) return bad("the rate must be in (0, 1000] fps");
      break;
    case CameraFault::kFrameLoss:
      if (!(a > 0 && a <= 1)) return bad("the loss must be in (0, 100] %, as a fraction (0, 1]");
      break;
    case CameraFault::kDepthHoles:
      if (!(a > 0 && a <= 0.9))
        return bad("the hole coverage must be in (0, 90] %, as a fraction (0, 0.9]");
      break;
    case CameraFault::kDepthNoise:
      if (!(a >= 1 && a <= 100)) return bad("the noise factor must be in [1, 100]");
      break;
    case CameraFault::kDepthBias:
      if (!(a > -0.5 && a <= 1))
        return bad("the bias must be in (-50, 100] %, as a fraction (-0.5, 1]");
      break;
    default:
      break;
  }
  return "";
}

Status FaultSpec::Validate() const {
  const std::string problem = SpecProblem(*this);
  return problem.empty() ? OkStatus() : SpecError(FaultSpecToString(*this), problem);
}

StatusOr<FaultSpec> ParseFaultSpec(const std::string& s) {
  FaultSpec spec;
  if (s == "none") return spec;
  const size_t at = s.find('@');
  if (at == std::string::npos) return SpecError(s, "expected KIND@START");
  const std::string name = s.substr(0, at);
  const KindInfo* info = nullptr;
  for (const KindInfo& i : kKinds)
    if (name == i.name && i.kind != CameraFault::kNone) info = &i;
  if (!info) return SpecError(s, "unknown fault \"" + name + "\"");
  spec.kind = info->kind;

  std::string times = s.substr(at + 1), amount;
  const size_t colon = times.find(':');
  const bool has_amount = colon != std::string::npos;
  if (has_amount) {
    amount = times.substr(colon + 1);
    times = times.substr(0, colon);
  }
  auto time = [](std::string t) -> std::optional<double> {
    if (EndsWith(t, "s")) t.pop_back();
    return ParseFiniteNumber(t);
  };
  const size_t dash = times.find('-');
  auto start = time(times.substr(0, dash));
  if (!start) return SpecError(s, "bad start time \"" + times.substr(0, dash) + "\" (seconds)");
  spec.start_s = *start;
  if (dash != std::string::npos) {
    auto end = time(times.substr(dash + 1));
    if (!end) return SpecError(s, "bad end time \"" + times.substr(dash + 1) + "\" (seconds)");
    spec.end_s = *end;
  }

  std::optional<double> v;
  const char* unit = "";
  switch (spec.kind) {
    case CameraFault::kDropout:
    case CameraFault::kFreeze:
      if (has_amount) return SpecError(s, std::string(info->name) + " takes no amount");
      break;
    case CameraFault::kDelay:
    case CameraFault::kTimeJump:
    case CameraFault::kDesync:
    case CameraFault::kTimeBack:
      unit = "a duration such as 200ms or 1s";
      if (!has_amount && spec.kind == CameraFault::kTimeBack)
        v = 0.5;
      else if (has_amount)
        v = ParseDuration(amount);
      break;
    case CameraFault::kRateDrop:
      unit = "a rate such as 5fps";
      if (has_amount) v = ParseWithSuffix(amount, "fps", 1.0);
      break;
    case CameraFault::kFrameLoss:
    case CameraFault::kDepthBias:
    case CameraFault::kDepthHoles:
      unit = "a percentage such as 30%";
      if (!has_amount && spec.kind == CameraFault::kDepthHoles)
        v = 0.3;
      else if (has_amount)
        v = ParseWithSuffix(amount, "%", 0.01);
      break;
    case CameraFault::kDepthNoise:
      unit = "a factor such as 5x";
      if (has_amount) v = ParseWithSuffix(amount, "x", 1.0);
      break;
    default:
      break;
  }
  if (*unit) {
    if (!has_amount && !v)
      return SpecError(s, std::string(info->name) + " needs an amount: " + unit);
    if (!v) return SpecError(s, "bad amount \"" + amount + "\": expected " + unit);
    spec.amount = *v;
  }
  const std::string problem = SpecProblem(spec);
  if (!problem.empty()) return SpecError(s, problem);
  return spec;
}

std::string FaultSpecToString(const FaultSpec& spec) {
  if (spec.kind == CameraFault::kNone) return "none";
  std::string out = std::string(CameraFaultName(spec.kind)) + "@" + Num(spec.start_s);
  if (!spec.open_end()) out += "-" + Num(spec.end_s);
  switch (spec.kind) {
    case CameraFault::kDelay:
    case CameraFault::kTimeBack:
    case CameraFault::kTimeJump:
    case CameraFault::kDesync:
      return out + ":" + Duration(spec.amount);
    case CameraFault::kRateDrop:
      return out + ":" + Num(spec.amount) + "fps";
    case CameraFault::kFrameLoss:
    case CameraFault::kDepthHoles:
    case CameraFault::kDepthBias:
      return out + ":" + Num(spec.amount * 100) + "%";
    case CameraFault::kDepthNoise:
      return out + ":" + Num(spec.amount) + "x";
    default:
      return out;
  }
}

FaultyFrameSource::FaultyFrameSource(std::unique_ptr<FrameSource> inner, const FaultSpec& spec)
    : inner_(std::move(inner)),
      spec_(spec),
      start_us_(ToUs(spec.start_s)),
      end_us_(spec.open_end() ? INT64_MAX : ToUs(spec.end_s)),
      amount_us_(ToUs(spec.amount)),
      loss_rng_(SplitMix(spec.seed)) {}

StatusOr<std::unique_ptr<FaultyFrameSource>> FaultyFrameSource::Create(
    std::unique_ptr<FrameSource> inner, const FaultSpec& spec) {
  if (!inner) return InvalidArgumentError("FaultyFrameSource: no inner source");
  GPOS_RETURN_IF_ERROR(spec.Validate());
  return std::unique_ptr<FaultyFrameSource>(new FaultyFrameSource(std::move(inner), spec));
}

std::string FaultyFrameSource::description() const {
  return inner_->description() + " with fault " + FaultSpecToString(spec_);
}

std::optional<int64_t> FaultyFrameSource::frame_count() const {
  switch (spec_.kind) {
    case CameraFault::kDropout:
    case CameraFault::kRateDrop:
    case CameraFault::kFrameLoss:
      return std::nullopt;
    default:
      return inner_->frame_count();
  }
}

StatusOr<std::optional<Frame>> FaultyFrameSource::Next() {
  if (ended_) return std::optional<Frame>();
  while (true) {
    GPOS_ASSIGN_OR_RETURN(std::optional<Frame> in, inner_->Next());
    if (!in) {
      ended_ = true;
      return std::optional<Frame>();
    }
    Frame f = std::move(*in);
    if (!first_t_) first_t_ = f.timestamp;
    const Timestamp capture = f.timestamp;  // the true capture time
    const int64_t rel = capture.us - first_t_->us;
    const bool active = spec_.kind != CameraFault::kNone && rel >= start_us_ && rel < end_us_;
    Timestamp delivered = capture;
    std::optional<Timestamp> depth_t;
    if (f.has_depth()) depth_t = capture;

    switch (spec_.kind) {
      case CameraFault::kDropout:
        if (active) {
          ++dropped_;
          if (spec_.open_end()) {
            ended_ = true;
            return std::optional<Frame>();
          }
          continue;
        }
        break;
      case CameraFault::kRateDrop:
        if (active) {
          // Slot of 1/amount s since START; 1 ms of slack for capture times rounded to whole us.
          const int64_t slot = static_cast<int64_t>(
              std::floor(static_cast<double>(rel - start_us_ + 1000) * 1e-6 * spec_.amount));
          if (slot == last_rate_slot_) {
            ++dropped_;
            continue;
          }
          last_rate_slot_ = slot;
        }
        break;
      case CameraFault::kFrameLoss:
        if (active && std::uniform_real_distribution<double>(0.0, 1.0)(loss_rng_) < spec_.amount) {
          ++dropped_;
          continue;
        }
        break;
      case CameraFault::kFreeze:
        if (active) {
          if (!frozen_) {
            frozen_.emplace();
            const Frame& src = good_.color.empty() && good_.depth.empty() ? f : good_;
            frozen_->color = src.color.clone();
            frozen_->depth = src.depth.clone();
          }
          f.color = frozen_->color.clone();
          f.depth = frozen_->depth.clone();
        } else {
          good_.color = f.color.clone();
          good_.depth = f.depth.clone();
          frozen_.reset();
        }
        break;
      case CameraFault::kDelay:
        if (active) delivered.us += amount_us_;
        break;
      case CameraFault::kTimeBack:
        if (active) f.timestamp.us -= amount_us_;
        break;
      case CameraFault::kTimeJump:
        if (active) f.timestamp.us += amount_us_;
        break;
      case CameraFault::kDesync:
        if (f.has_depth()) {
          depth_history_.emplace_back(capture, f.depth.clone());
          while (depth_history_.size() > 1 && depth_history_[1].first.us <= capture.us - amount_us_)
            depth_history_.pop_front();  // keep the newest one at least amount old, and later ones
          if (active) {
            const auto& old = depth_history_.front();  // newest >= amount old, else the oldest
            f.depth = old.second.clone();
            depth_t = old.first;
          }
        }
        break;
      case CameraFault::kDepthHoles:
        if (active && f.has_depth()) ApplyHoles(f);
        break;
      case CameraFault::kDepthNoise:
        if (active && f.has_depth()) ApplyNoise(f);
        break;
      case CameraFault::kDepthBias:
        if (active && f.has_depth()) ApplyBias(f);
        break;
      case CameraFault::kNone:
        break;
    }
    if (depth_t && spec_.kind != CameraFault::kDesync)
      depth_t = f.timestamp;                                          // time faults move both
    if (have_arrival_ && delivered < arrival_) delivered = arrival_;  // arrivals never go back
    arrival_ = delivered;
    have_arrival_ = true;
    last_depth_capture_ = depth_t;
    last_faulted_ = active;
    return std::optional<Frame>(std::move(f));
  }
}

void FaultyFrameSource::ApplyHoles(Frame& f) const {
  cv::RNG rng(FrameSeed(spec_.seed, f.id, 0x401e5));
  const int w = f.depth.cols, h = f.depth.rows;
  cv::Mat mask = cv::Mat::zeros(h, w, CV_8UC1);
  for (const cv::Point& c : RingCentres(inner_->TruthForLastFrame()))
    cv::circle(mask, c, kRingHoleRadiusPx, cv::Scalar(255), cv::FILLED);
  const double target = spec_.amount * static_cast<double>(w) * h;
  // One disc at a time, so the coverage overshoots the target by at most one disc.
  for (int k = 0; k < 10000 && cv::countNonZero(mask) < target; ++k) {
    const cv::Point c(rng.uniform(0, w), rng.uniform(0, h));
    cv::circle(mask, c, rng.uniform(10, 41), cv::Scalar(255), cv::FILLED);
  }
  cv::Mat depth = f.depth.clone();
  depth.setTo(0, mask);
  f.depth = depth;
}

void FaultyFrameSource::ApplyNoise(Frame& f) const {
  cv::RNG rng(FrameSeed(spec_.seed, f.id, 0x7015e));
  cv::Mat n(f.depth.size(), CV_32FC1);
  rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
  const double extra = std::sqrt(spec_.amount * spec_.amount - 1.0) * kDepthNoiseSigmaAt1mMm;
  cv::Mat out(f.depth.size(), CV_16UC1);
  for (int y = 0; y < out.rows; ++y) {
    const uint16_t* d = f.depth.ptr<uint16_t>(y);
    const float* r = n.ptr<float>(y);
    uint16_t* o = out.ptr<uint16_t>(y);
    for (int x = 0; x < out.cols; ++x) {
      if (d[x] == 0) {
        o[x] = 0;
        continue;
      }
      const double z_m = d[x] * 1e-3;
      const double v = std::round(d[x] + r[x] * extra * z_m * z_m);
      o[x] = static_cast<uint16_t>(std::clamp(v, 1.0, 65535.0));
    }
  }
  f.depth = out;
}

void FaultyFrameSource::ApplyBias(Frame& f) const {
  cv::Mat out(f.depth.size(), CV_16UC1);
  const double scale = 1.0 + spec_.amount;
  for (int y = 0; y < out.rows; ++y) {
    const uint16_t* d = f.depth.ptr<uint16_t>(y);
    uint16_t* o = out.ptr<uint16_t>(y);
    for (int x = 0; x < out.cols; ++x)
      o[x] =
          d[x] == 0 ? 0 : static_cast<uint16_t>(std::clamp(std::round(d[x] * scale), 1.0, 65535.0));
  }
  f.depth = out;
}

}  // namespace gpos::io
