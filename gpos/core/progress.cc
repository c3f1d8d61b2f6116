// gpos/core/progress.cc
#include "gpos/core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace gpos {

ProgressBar::ProgressBar(std::string label, int64_t total, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total) {
  tty_ = ::isatty(STDERR_FILENO) == 1;
  start_ = last_print_ = std::chrono::steady_clock::now();
}

ProgressBar::~ProgressBar() { Done(); }

double ProgressBar::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void ProgressBar::SetSuffix(const std::string& s) {
  std::lock_guard<std::mutex> lock(mu_);
  suffix_ = s;
}

void ProgressBar::Tick(int64_t n) {
  std::lock_guard<std::mutex> lock(mu_);
  count_ += n;
  auto now = std::chrono::steady_clock::now();
  if (tty_) {
    if (now - last_print_ > std::chrono::milliseconds(250) || count_ >= total_) {
      last_print_ = now;
      Print(false);
    }
  } else {
    int decile = total_ > 0 ? static_cast<int>(10 * count_ / total_) : 0;
    if (decile != last_decile_) {
      last_decile_ = decile;
      Print(false);
    }
  }
}

void ProgressBar::Done() {
  std::lock_guard<std::mutex> lock(mu_);
  if (done_) return;
  done_ = true;
  Print(true);
}

void ProgressBar::Print(bool final) {
  double el = elapsed_s();
  double rate = el > 0 ? count_ / el : 0.0;
  double eta = (rate > 0 && total_ > count_) ? (total_ - count_) / rate : 0.0;
  constexpr int kWidth = 24;
  int filled = total_ > 0 ? static_cast<int>(kWidth * count_ / total_) : 0;
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
  bar[kWidth] = 0;
  int eta_s = static_cast<int>(eta + 0.5);
  std::fprintf(stderr, "%s%s [%s] %lld/%lld  %.1f %s/s  %s %d:%02d%s%s%s", tty_ ? "\r" : "", label_.c_str(), bar,
               static_cast<long long>(count_), static_cast<long long>(total_), rate, unit_.c_str(),
               final ? "took" : "ETA", final ? static_cast<int>(el) / 60 : eta_s / 60,
               final ? static_cast<int>(el) % 60 : eta_s % 60, suffix_.empty() ? "" : "  ", suffix_.c_str(),
               (final || !tty_) ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace gpos
