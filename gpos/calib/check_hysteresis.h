// gpos/calib/check_hysteresis.h: the verdict of a check repeated on every frame (or every estimate),
// with hysteresis: healthy only after `verify` good results in a row, faulted again after `fault`
// bad ones in a row. It starts unhealthy and unverified (nothing has been checked yet). Shared by
// the depth-scale check (depth_reference.h) and the camera-pose check (room_pose.h), which give
// the same counts their own words.
//
//   CheckHysteresis h(/*verify=*/5, /*fault=*/2);
//   ok ? h.Good() : h.Bad("depth 3.1 % long");
//   if (!h.healthy()) reason = h.bad_run() > 0 ? h.last_bad_reason() : h.Recovering("good checks");
#pragma once

#include <string>
#include <utility>

namespace gpos::calib {

class CheckHysteresis {
 public:
  CheckHysteresis(int verify, int fault) : verify_(verify), fault_(fault) {}

  void Good() {
    ++good_run_;
    bad_run_ = 0;
    if (good_run_ >= verify_) healthy_ = verified_once_ = true;
  }
  void Bad(std::string reason) {
    ++bad_run_;
    good_run_ = 0;
    last_bad_reason_ = std::move(reason);
    if (bad_run_ >= fault_) healthy_ = false;
  }

  bool healthy() const { return healthy_; }
  bool verified_once() const { return verified_once_; }
  int good_run() const { return good_run_; }
  int bad_run() const { return bad_run_; }
  int verify() const { return verify_; }
  const std::string& last_bad_reason() const { return last_bad_reason_; }
  // "<last bad reason> (recovering: 2 of 5 <unit>)": the words for a faulted check now passing.
  std::string Recovering(const std::string& unit) const {
    return last_bad_reason_ + " (recovering: " + std::to_string(good_run_) + " of " + std::to_string(verify_) + " " +
           unit + ")";
  }

 private:
  int verify_, fault_;
  int good_run_ = 0, bad_run_ = 0;
  bool healthy_ = false, verified_once_ = false;
  std::string last_bad_reason_;
};

}  // namespace gpos::calib
