// Encode -> decode round trip of the detector's dense targets, and option validation.
#include "gpos/stages/detector/detector_codec.h"

#include <gtest/gtest.h>

#include <random>

#include "gpos/core/hand.h"

namespace gpos::detector {
namespace {

// The targets as a perfect network output: heat as probabilities, then the regression channels.
std::vector<float> AsOutput(const DetectorTargets& t) {
  std::vector<float> out = t.heat;
  out.insert(out.end(), t.reg.begin(), t.reg.end());
  return out;
}

TEST(DetectorCodecTest, RoundTripRecoversBoxAngleAndVector) {
  DetectorCodec codec(DetectorCodecOptions{});
  std::mt19937_64 rng(7767517);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    // Hands well apart (one per 80 px column) plus one body and one bed.
    std::vector<CodecObject> objs;
    for (int k = 0; k < 3; ++k) {
      CodecObject h;
      h.class_index = 0;
      const double cx = 40 + 100 * k + 20 * u(rng), cy = 40 + 160 * u(rng);
      const double w = 12 + 20 * u(rng), hh = 12 + 20 * u(rng);
      h.box = Box2d{cx - w / 2, cy - hh / 2, cx + w / 2, cy + hh / 2};
      h.angle_deg = WrapAngleDeg(360 * u(rng) - 180);
      h.assoc_px = Vec2d(120 * u(rng) - 60, 120 * u(rng) - 60);
      objs.push_back(h);
    }
    // The patient's body centred on the bed, hands anywhere (also over the body's centre).
    CodecObject body{1, Box2d{45.25, 50.7, 265.25, 199.3}, std::nullopt, std::nullopt};
    CodecObject bed{2, Box2d{10, 20, 300.5, 230}, std::nullopt, std::nullopt};
    objs.push_back(body);
    objs.push_back(bed);
    DetectorTargets t = codec.Encode(objs);
    EXPECT_EQ(t.num_objects, 5);
    std::vector<float> out = AsOutput(t);
    std::vector<RawDetection> dets = codec.Decode(out.data(), 0.99f, 100, /*apply_sigmoid=*/false);
    ASSERT_EQ(dets.size(), objs.size()) << "trial " << trial;
    for (const CodecObject& o : objs) {
      const RawDetection* best = nullptr;
      for (const RawDetection& d : dets)
        if (d.class_index == o.class_index && (!best || IoU(d.box, o.box) > IoU(best->box, o.box))) best = &d;
      ASSERT_NE(best, nullptr);
      EXPECT_NEAR(best->box.x0, o.box.x0, 1e-3);
      EXPECT_NEAR(best->box.y0, o.box.y0, 1e-3);
      EXPECT_NEAR(best->box.x1, o.box.x1, 1e-3);
      EXPECT_NEAR(best->box.y1, o.box.y1, 1e-3);
      if (o.angle_deg) { EXPECT_NEAR(AngleDiffDeg(best->angle_deg, *o.angle_deg), 0.0, 1e-3); }
      if (o.assoc_px) { EXPECT_NEAR((best->assoc_px - *o.assoc_px).norm(), 0.0, 1e-3); }
    }
  }
}

TEST(DetectorCodecTest, HandAndBodyWithTheSameCentreKeepTheirOwnBoxes) {
  DetectorCodec codec(DetectorCodecOptions{});
  // A hand centred exactly on a body's centre (the OK sign over the patient's middle).
  CodecObject body{1, Box2d{100, 80, 200, 160}, std::nullopt, std::nullopt};
  CodecObject hand{0, Box2d{140, 110, 160, 130}, 30.0, Vec2d(0, 0)};
  DetectorTargets t = codec.Encode({body, hand});
  const int gw = t.grid_w, hw = t.grid_w * t.grid_h;
  const int k = 30 * gw + 37;  // centre cell (150/4, 120/4)
  EXPECT_FLOAT_EQ(t.box_mask[k], 1.f);
  // Each class keeps its own box in the shared cell.
  EXPECT_NEAR(std::exp(t.reg[(kRegBox + 2) * hw + k]) * 4, 20.0, 1e-4);
  EXPECT_NEAR(std::exp(t.reg[(kRegBox + 4 + 2) * hw + k]) * 4, 100.0, 1e-4);
  EXPECT_FLOAT_EQ(t.box_mask[0 * hw + k], 1.f);
  EXPECT_FLOAT_EQ(t.box_mask[1 * hw + k], 1.f);
  EXPECT_FLOAT_EQ(t.angle_mask[k], 1.f);
  EXPECT_FLOAT_EQ(t.heat[0 * hw + k], 1.f);
  EXPECT_FLOAT_EQ(t.heat[1 * hw + k], 1.f);
}

TEST(DetectorCodecTest, SmallerHandKeepsCellsSharedWithAnotherHand) {
  DetectorCodec codec(DetectorCodecOptions{});
  CodecObject big{0, Box2d{130, 100, 170, 140}, 10.0, std::nullopt};
  CodecObject small{0, Box2d{142, 112, 158, 128}, -40.0, std::nullopt};
  for (const auto& order : {std::vector<CodecObject>{big, small}, std::vector<CodecObject>{small, big}}) {
    DetectorTargets t = codec.Encode(order);
    const int hw = t.grid_w * t.grid_h, k = 30 * t.grid_w + 37;
    EXPECT_NEAR(std::exp(t.reg[(kRegBox + 2) * hw + k]) * 4, 16.0, 1e-4);
    EXPECT_NEAR(std::atan2(t.reg[kRegAngle * hw + k], t.reg[(kRegAngle + 1) * hw + k]) * 180 / M_PI, -40.0,
                1e-4);
  }
}

TEST(DetectorCodecTest, UnknownAngleAndOwnerAreNotSupervised) {
  DetectorCodec codec(DetectorCodecOptions{});
  CodecObject hand{0, Box2d{40, 40, 70, 70}, std::nullopt, std::nullopt};
  DetectorTargets t = codec.Encode({hand});
  float box = 0, angle = 0, assoc = 0;
  ASSERT_EQ(t.box_mask.size(), 3 * t.angle_mask.size());
  for (float v : t.box_mask) box += v;
  for (size_t i = 0; i < t.angle_mask.size(); ++i) {
    angle += t.angle_mask[i];
    assoc += t.assoc_mask[i];
  }
  EXPECT_EQ(box, 9.f);
  EXPECT_EQ(angle, 0.f);
  EXPECT_EQ(assoc, 0.f);
}

TEST(DetectorCodecTest, ObjectsOutsideTheGridAreSkipped) {
  DetectorCodec codec(DetectorCodecOptions{});
  DetectorTargets t = codec.Encode({{0, Box2d{-50, -50, -10, -10}, std::nullopt, std::nullopt},
                                    {7, Box2d{10, 10, 20, 20}, std::nullopt, std::nullopt}});
  EXPECT_EQ(t.num_objects, 0);
}

TEST(DetectorCodecTest, ValidateRejectsBadSizes) {
  DetectorCodecOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.input_width_px = 330;
  EXPECT_FALSE(o.Validate().ok());
  EXPECT_NE(o.Validate().message().find("330x240"), std::string::npos);
  o = DetectorCodecOptions{};
  o.stride = 3;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace gpos::detector
