// gpos/core/time.h: frame ids, monotonic timestamps and an injectable clock.
//
// Timestamps are monotonic microseconds (never wall time) so that rules such as "OK held for
// 3.0 s" are immune to wall-clock steps. Components take a Clock& instead of reading time.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

namespace gpos {

using FrameId = int64_t;

// Monotonic capture time in microseconds since an arbitrary origin.
struct Timestamp {
  int64_t us = 0;
  static Timestamp FromSeconds(double s) { return Timestamp{static_cast<int64_t>(s * 1e6 + (s >= 0 ? 0.5 : -0.5))}; }
  static Timestamp FromMillis(double ms) { return FromSeconds(ms * 1e-3); }
  double seconds() const { return static_cast<double>(us) * 1e-6; }
  double millis() const { return static_cast<double>(us) * 1e-3; }
  friend bool operator<(Timestamp a, Timestamp b) { return a.us < b.us; }
  friend bool operator<=(Timestamp a, Timestamp b) { return a.us <= b.us; }
  friend bool operator>(Timestamp a, Timestamp b) { return a.us > b.us; }
  friend bool operator>=(Timestamp a, Timestamp b) { return a.us >= b.us; }
  friend bool operator==(Timestamp a, Timestamp b) { return a.us == b.us; }
  friend bool operator!=(Timestamp a, Timestamp b) { return a.us != b.us; }
};

// Difference b - a in seconds.
inline double SecondsBetween(Timestamp a, Timestamp b) { return static_cast<double>(b.us - a.us) * 1e-6; }

class Clock {
 public:
  virtual ~Clock() = default;
  virtual Timestamp Now() const = 0;
};

// std::chrono::steady_clock.
class SteadyClock final : public Clock {
 public:
  Timestamp Now() const override {
    auto d = std::chrono::steady_clock::now().time_since_epoch();
    return Timestamp{std::chrono::duration_cast<std::chrono::microseconds>(d).count()};
  }
};

// A clock the test (or the simulator) advances by hand. Safe to read from other threads while
// one thread sets it (the simulated table's threads read the twin's virtual time).
class ManualClock final : public Clock {
 public:
  explicit ManualClock(Timestamp start = {}) : now_us_(start.us) {}
  Timestamp Now() const override { return Timestamp{now_us_.load(std::memory_order_acquire)}; }
  void Set(Timestamp t) { now_us_.store(t.us, std::memory_order_release); }
  void AdvanceSeconds(double s) { now_us_.fetch_add(static_cast<int64_t>(s * 1e6 + 0.5)); }

 private:
  std::atomic<int64_t> now_us_;
};

// The wall-clock date and time now, UTC, to the second: "2026-12-17T04:00:00Z" (for the records
// of files: recordings, calibrations). Never for timing: use a Clock.
std::string NowUtcIso8601();

}  // namespace gpos
