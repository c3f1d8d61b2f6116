// gpos/nn/mobileone_test.cc: MobileOne re-parameterisation is exact (to float rounding): for random
// weights and random BN statistics in eval mode, every block kind (stride 1/2, depthwise /
// pointwise / full, with and without the identity branch, k = 1..4) and the whole pose net give the
// same output before and after Reparameterize().
#include <gtest/gtest.h>

#include <tuple>

#include "gpos/nn/mobileone.h"
#include "gpos/nn/onnx_graph.h"
#include "gpos/nn/onnx_test_util.h"
#include "gpos/nn/pose_net.h"

namespace gpos::nn {
namespace {

void RandomizeBatchNorm(torch::nn::Module& m) { nn::testing::RandomizeBatchNorms(m); }

// max |a - b| relative to max(1, max |a|).
double RelDiff(const torch::Tensor& a, const torch::Tensor& b) {
  const double scale = std::max(1.0, a.abs().max().item<double>());
  return (a - b).abs().max().item<double>() / scale;
}

constexpr double kRelTol = 1e-4;

TEST(FoldBatchNorm, FoldedConvEqualsConvThenBn) {
  torch::manual_seed(7767517);
  ConvBn cb(5, 7, 3, 2);
  RandomizeBatchNorm(*cb);
  cb->eval();
  torch::Tensor x = torch::randn({2, 5, 11, 9});
  auto [w, b] = cb->Fused();
  torch::Tensor folded = torch::conv2d(x, w, b, 2, 1);
  EXPECT_LT(RelDiff(cb->forward(x), folded), kRelTol);
}

enum class Kind { kFull, kDepthwise, kPointwise };

// (kind, stride, identity (in == out), branches)
class BlockEquivalence : public ::testing::TestWithParam<std::tuple<Kind, int, bool, int>> {};

TEST_P(BlockEquivalence, ReparameterizedEqualsTrainingForm) {
  const auto [kind, stride, same, k] = GetParam();
  torch::manual_seed(7767517 + stride * 10 + k);
  const int in = 6;
  int out = same ? in : 10, kernel = 3, groups = 1;
  if (kind == Kind::kDepthwise) {
    out = same ? in : 2 * in;  // channel multiplier 2 when not identity
    groups = in;
  }
  if (kind == Kind::kPointwise) kernel = 1;
  MobileOneBlock block(in, out, kernel, stride, groups, k);
  RandomizeBatchNorm(*block);
  block->eval();
  torch::NoGradGuard no_grad;
  torch::Tensor x = torch::randn({2, in, 13, 10});
  torch::Tensor before = block->forward(x);
  block->Reparameterize();
  ASSERT_TRUE(block->reparameterized());
  EXPECT_EQ(block->parameters().size(), 2u);  // reparam_conv weight + bias only
  torch::Tensor after = block->forward(x);
  ASSERT_EQ(before.sizes(), after.sizes());
  EXPECT_LT(RelDiff(before, after), kRelTol);
  // Idempotent.
  block->Reparameterize();
  EXPECT_LT(RelDiff(before, block->forward(x)), kRelTol);
}

INSTANTIATE_TEST_SUITE_P(AllKinds, BlockEquivalence,
                         ::testing::Combine(::testing::Values(Kind::kFull, Kind::kDepthwise, Kind::kPointwise),
                                            ::testing::Values(1, 2), ::testing::Bool(), ::testing::Values(1, 2, 3, 4)));

TEST(MobileOneUnit, ReparameterizedEqualsTrainingForm) {
  torch::manual_seed(3);
  MobileOneUnit unit(8, 8, 1, 3);
  RandomizeBatchNorm(*unit);
  unit->eval();
  torch::NoGradGuard no_grad;
  torch::Tensor x = torch::randn({3, 8, 7, 7});
  torch::Tensor before = unit->forward(x);
  EXPECT_EQ(ReparameterizeMobileOne(*unit), 2);
  EXPECT_LT(RelDiff(before, unit->forward(x)), kRelTol);
}

TEST(MobileOnePoseNet, WholeNetworkReparameterizedEqualsTrainingForm) {
  torch::manual_seed(11);
  PoseNetOptions o;
  o.branches = 2;
  o.blocks = {1, 2, 2};
  PoseNet net(o);
  RandomizeBatchNorm(*net);
  net->eval();
  torch::NoGradGuard no_grad;
  torch::Tensor crop = torch::rand({2, 3, o.input_size, o.input_size}) * 255.0;
  torch::Tensor heat = torch::rand({2, 21, o.input_size / 2, o.input_size / 2});
  PoseNetOutput before = net->forward(crop, heat);
  const int n = ReparameterizeMobileOne(*net);
  // 2 stems, 2 x 1 head units, 2 fusion units, 2 + 2 middle units, 2 tails: 2 + 2*(1*2 + 2 + 4 + 2) blocks.
  EXPECT_EQ(n, 2 + 2 * (2 + 2 + 4 + 2));
  PoseNetOutput after = net->forward(crop, heat);
  EXPECT_LT(RelDiff(before.f_local, after.f_local), kRelTol);
  EXPECT_LT(RelDiff(before.f_global, after.f_global), kRelTol);
  EXPECT_LT(RelDiff(before.pose_mm, after.pose_mm), kRelTol);
  EXPECT_LT(RelDiff(before.ok_logit, after.ok_logit), kRelTol);
  EXPECT_LT(RelDiff(before.hagrid_logits, after.hagrid_logits), kRelTol);
  EXPECT_LT(RelDiff(before.cam_t, after.cam_t), kRelTol);
}

}  // namespace
}  // namespace gpos::nn
