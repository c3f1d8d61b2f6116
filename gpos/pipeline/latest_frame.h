// gpos/pipeline/latest_frame.h: LatestSlot<T>, a single-slot mailbox between a capture thread and
// a processing thread (HOUSE-STYLE.md §2: a latest-frame queue drops old frames, as ultralytics'
// stream_buffer = False does). The producer never blocks and never queues: Put() overwrites a
// value nobody has taken yet (and counts it as dropped), so the consumer always processes the
// newest frame and latency never builds up behind a slow stage.
//
// Inputs:  Put(T) from any thread; Take(timeout) / TryTake() from any thread (meant for one).
// Outputs: the newest value not yet taken, each value at most once.
// Failure modes (values): Take returns nullopt on timeout, or once the slot is closed and empty;
// Put after Close is refused (returns false, the value is discarded, not counted as dropped).
// A value put before Close is still handed out by the next Take (the last frame is not lost).
// Thread-safe: one mutex and one condition variable; Take waits on the steady clock.
//
//   LatestSlot<Frame> slot;
//   std::thread capture([&] { while (running) slot.Put(source.Next()); slot.Close(); });
//   while (std::optional<Frame> f = slot.Take(std::chrono::milliseconds(100))) Process(*f);
//   // nullopt: timed out (slot.closed() false: camera stalled -> stale-frame fault) or closed.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <utility>

namespace gpos::pipeline {

template <typename T>
class LatestSlot {
 public:
  LatestSlot() = default;
  LatestSlot(const LatestSlot&) = delete;
  LatestSlot& operator=(const LatestSlot&) = delete;

  // Stores value, replacing (and counting as dropped) an unconsumed one, and wakes a waiting Take.
  // Returns false, storing nothing, after Close().
  bool Put(T value) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (closed_) return false;
      if (value_) ++dropped_;
      value_ = std::move(value);
      ++put_;
    }
    cv_.notify_one();
    return true;
  }

  // Waits up to timeout for a value not yet taken and returns it; nullopt on timeout or when the
  // slot is closed and empty.
  template <class Rep, class Period>
  std::optional<T> Take(std::chrono::duration<Rep, Period> timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, timeout, [this] { return value_.has_value() || closed_; });
    return TakeLocked();
  }

  // Returns a value not yet taken, without waiting.
  std::optional<T> TryTake() {
    std::lock_guard<std::mutex> lock(mu_);
    return TakeLocked();
  }

  // Refuses further Puts and wakes every waiting Take.
  void Close() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      closed_ = true;
    }
    cv_.notify_all();
  }

  bool closed() const {
    std::lock_guard<std::mutex> lock(mu_);
    return closed_;
  }
  int64_t put_count() const {  // accepted Puts
    std::lock_guard<std::mutex> lock(mu_);
    return put_;
  }
  int64_t taken_count() const {
    std::lock_guard<std::mutex> lock(mu_);
    return taken_;
  }
  int64_t dropped_count() const {  // values overwritten before anyone took them
    std::lock_guard<std::mutex> lock(mu_);
    return dropped_;
  }

 private:
  std::optional<T> TakeLocked() {
    if (!value_) return std::nullopt;
    std::optional<T> out = std::move(value_);
    value_.reset();
    ++taken_;
    return out;
  }

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::optional<T> value_;
  bool closed_ = false;
  int64_t put_ = 0, taken_ = 0, dropped_ = 0;
};

}  // namespace gpos::pipeline
