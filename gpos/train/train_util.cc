// gpos/train/train_util.cc: see the header.
#include "gpos/train/train_util.h"

#include <algorithm>
#include <cmath>

namespace gpos::train {

uint64_t MixSeed(uint64_t a, uint64_t b) {
  uint64_t x = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull + (a << 6) + (a >> 2));
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 27;
  return x;
}

WarmupCosineSchedule WarmupCosineSchedule::Make(double peak, int64_t total_steps, double warmup_frac) {
  WarmupCosineSchedule s;
  s.peak = peak;
  s.total = total_steps;
  s.warmup = std::max<int64_t>(1, static_cast<int64_t>(warmup_frac * total_steps));
  return s;
}

double WarmupCosineSchedule::At(int64_t step) const {
  if (step < warmup) return peak * (0.1 + 0.9 * static_cast<double>(step) / warmup);
  const double t = static_cast<double>(step - warmup) / std::max<int64_t>(1, total - warmup);
  return peak * (0.02 + 0.98 * 0.5 * (1 + std::cos(3.14159265358979 * std::min(1.0, t))));
}

std::vector<std::string> CopyMatchingWeights(torch::nn::Module& src, torch::nn::Module& dst) {
  torch::NoGradGuard no_grad;
  std::vector<std::string> missing;
  auto copy = [&](const torch::OrderedDict<std::string, torch::Tensor>& from,
                  torch::OrderedDict<std::string, torch::Tensor> to) {
    for (auto& d : to) {
      const torch::Tensor* s = from.find(d.key());
      if (!s) {
        missing.push_back(d.key());
        continue;
      }
      TORCH_CHECK(s->sizes() == d.value().sizes(), "CopyMatchingWeights: ", d.key(), " is ", s->sizes(),
                  " in the source and ", d.value().sizes(), " here");
      d.value().copy_(*s);
    }
  };
  copy(src.named_parameters(), dst.named_parameters());
  copy(src.named_buffers(), dst.named_buffers());
  return missing;
}

void CopyWeights(torch::nn::Module& src, torch::nn::Module& dst) {
  const std::vector<std::string> missing = CopyMatchingWeights(src, dst);
  TORCH_CHECK(missing.empty(), "CopyWeights: the source has no ", missing.empty() ? "" : missing.front(), " (",
              missing.size(), " tensors missing)");
}

}  // namespace gpos::train
