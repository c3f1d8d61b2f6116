// gpos/core/progress.h: a progress bar for long jobs, on stderr.
//
//   ProgressBar bar("benchmark", 4000);
//   for (...) { ...; bar.Tick(); }
//   bar.Done();
// prints "benchmark [##########..........]  2000/4000  61.2 it/s  ETA 0:33", at most 4 times a
// second, and a plain line per 10 % when stderr is not a terminal (CI logs stay short).
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace gpos {

class ProgressBar {
 public:
  ProgressBar(std::string label, int64_t total, std::string unit = "it");
  ~ProgressBar();
  void Tick(int64_t n = 1);
  // Extra text shown after the rate, e.g. "loss 0.41".
  void SetSuffix(const std::string& s);
  void Done();
  int64_t count() const { return count_; }
  double elapsed_s() const;

 private:
  void Print(bool final);
  std::string label_, unit_, suffix_;
  int64_t total_ = 0, count_ = 0;
  int last_decile_ = -1;
  bool tty_ = false, done_ = false;
  std::chrono::steady_clock::time_point start_, last_print_;
  std::mutex mu_;
};

}  // namespace gpos
