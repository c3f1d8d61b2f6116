// gpos/workflow/camera_health.cc: rule-11 camera health on injected time.
#include "gpos/workflow/camera_health.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <vector>

namespace gpos::workflow {
namespace {

int64_t ToUs(double s) { return static_cast<int64_t>(std::llround(s * 1e6)); }

// Up to 3 decimals, trailing zeros trimmed ("230", "100.001", "1.2").
std::string Trimmed(double v) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  std::string s = buf;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}
std::string Ms(int64_t us) { return Trimmed(static_cast<double>(us) * 1e-3); }   // milliseconds
std::string Sec(int64_t us) { return Trimmed(static_cast<double>(us) * 1e-6); }  // seconds

std::string Num(double v, const char* fmt) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

std::string Join(const std::vector<std::string>& parts) {
  std::string out;
  for (const std::string& p : parts) {
    if (!out.empty()) out += "; ";
    out += p;
  }
  return out;
}

}  // namespace

Status CameraHealthOptions::Validate() const {
  std::ostringstream os;
  auto finite = [](double v) { return std::isfinite(v); };
  if (!(finite(max_frame_age_s) && max_frame_age_s > 0 && max_frame_age_s <= 10))
    os << "max_frame_age_s must be in (0, 10], got " << max_frame_age_s;
  else if (!(finite(min_rate_fps) && min_rate_fps > 0 && min_rate_fps <= 1000))
    os << "min_rate_fps must be in (0, 1000], got " << min_rate_fps;
  else if (!(finite(rate_window_s) && rate_window_s > 0 && rate_window_s <= 60))
    os << "rate_window_s must be in (0, 60], got " << rate_window_s;
  else if (min_rate_fps * rate_window_s < 1.0 - 1e-9)
    os << "min_rate_fps * rate_window_s must be >= 1 (one frame per window at least), got "
       << min_rate_fps << " * " << rate_window_s;
  else if (freeze_frames < 2 || freeze_frames > 1000)
    os << "freeze_frames must be in [2, 1000], got " << freeze_frames;
  else if (!(finite(max_sync_skew_s) && max_sync_skew_s >= 0 && max_sync_skew_s <= 10))
    os << "max_sync_skew_s must be in [0, 10], got " << max_sync_skew_s;
  else if (!(finite(max_jump_s) && max_jump_s > 0 && max_jump_s <= 3600))
    os << "max_jump_s must be in (0, 3600], got " << max_jump_s;
  else
    return OkStatus();
  return InvalidArgumentError("CameraHealthOptions: " + os.str());
}

CameraHealthMonitor::CameraHealthMonitor(const CameraHealthOptions& o)
    : options_(o),
      max_age_us_(ToUs(o.max_frame_age_s)),
      window_us_(ToUs(o.rate_window_s)),
      max_skew_us_(ToUs(o.max_sync_skew_s)),
      max_jump_us_(ToUs(o.max_jump_s)),
      required_frames_(static_cast<int>(std::ceil(o.min_rate_fps * o.rate_window_s - 1e-9))) {}

StatusOr<CameraHealthMonitor> CameraHealthMonitor::Create(const CameraHealthOptions& o) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  return CameraHealthMonitor(o);
}

CameraVerdict CameraHealthMonitor::OnFrame(const FrameArrival& a) {
  std::vector<std::string> reasons;
  const bool first = frames_seen_ == 0;

  // Order and clock checks against the previous frame.
  if (!first) {
    if (a.frame <= last_id_) reasons.push_back("frame id not increasing");
    const int64_t dc = a.capture.us - last_capture_.us;
    const int64_t dn = a.now.us - last_now_.us;
    if (dc < 0)
      reasons.push_back("timestamp went back " + Ms(-dc) + " ms");
    else if (dc == 0)
      reasons.push_back("timestamp not increasing");
    else if (dc - dn > max_jump_us_)
      reasons.push_back("timestamp jumped " + Sec(dc) + " s");
  }

  // Age of this frame at arrival.
  const int64_t age = a.now.us - a.capture.us;
  if (age > max_age_us_)
    reasons.push_back("frame age " + Ms(age) + " ms > " + Ms(max_age_us_) + " ms");
  else if (-age > max_age_us_)
    reasons.push_back("capture time " + Ms(-age) + " ms ahead of now");

  // Colour / depth synchronisation.
  if (a.depth_capture) {
    const int64_t skew = std::llabs(a.capture.us - a.depth_capture->us);
    if (skew > max_skew_us_)
      reasons.push_back("colour/depth skew " + Ms(skew) + " ms > " + Ms(max_skew_us_) + " ms");
  }

  // Freeze: identical fingerprints in a row.
  identical_run_ = (!first && a.fingerprint == last_fingerprint_) ? identical_run_ + 1 : 1;
  if (identical_run_ >= options_.freeze_frames)
    reasons.push_back("frozen: " + std::to_string(identical_run_) + " identical frames");

  // Rate over the window ending at this arrival.
  if (first) first_now_ = a.now;
  if (!first && a.now.us < last_now_.us) {
    reasons.push_back("arrival time went back");
    arrivals_.clear();
  }
  arrivals_.push_back(a.now.us);
  while (!arrivals_.empty() && arrivals_.front() <= a.now.us - window_us_) arrivals_.pop_front();
  const int count = static_cast<int>(arrivals_.size());
  if (count >= required_frames_) window_filled_once_ = true;
  if (count < required_frames_) {
    if (!window_filled_once_ && a.now.us - first_now_.us < window_us_)
      reasons.push_back("starting: " + std::to_string(count) + " of " +
                        std::to_string(required_frames_) + " frames in the " + Sec(window_us_) +
                        " s rate window");
    else
      reasons.push_back("rate " + Num(count / options_.rate_window_s, "%.1f") + " FPS < " +
                        Num(options_.min_rate_fps, "%g") + " FPS");
  }

  ++frames_seen_;
  last_id_ = a.frame;
  last_capture_ = a.capture;
  last_now_ = a.now;
  last_fingerprint_ = a.fingerprint;
  last_verdict_ = CameraVerdict{reasons.empty(), Join(reasons)};
  return last_verdict_;
}

CameraVerdict CameraHealthMonitor::Check(Timestamp now) const {
  if (frames_seen_ == 0) return CameraVerdict{false, "no frames yet"};
  const int64_t newest = std::min(last_capture_.us, last_now_.us);
  const int64_t silent = now.us - newest;
  if (silent > max_age_us_)
    return CameraVerdict{
        false, "stale: newest frame " + Ms(silent) + " ms old > " + Ms(max_age_us_) + " ms"};
  return last_verdict_;
}

}  // namespace gpos::workflow
