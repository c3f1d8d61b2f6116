// gpos/io/tum_test.cc: TUM RGB-D list parsing, associate.py matching, depth conversion to mm,
// and the reader's errors, on a fixture the test writes (no downloads).
#include "gpos/io/tum.h"

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "gpos/io/tum_fixture_for_tests.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::io {
namespace {

namespace fs = std::filesystem;
using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Pair;

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.size() != b.size()) return false;
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a.ptr(r), b.ptr(r), a.cols * a.elemSize()) != 0) return false;
  return true;
}

TEST(TumSourceTest, ReadsTheFixture) {
  TempDir tmp;
  const auto fx = testing::WriteTumFixture(tmp.path());
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, TumSource::Open(tmp.str() + "/", TumOptions()));
  EXPECT_EQ(src->frame_count(), 4);
  EXPECT_TRUE(src->has_depth());
  EXPECT_FALSE(src->T_scanner_from_camera().has_value());
  EXPECT_EQ(src->camera().fx, 525.0);
  EXPECT_EQ(src->camera().cx, 319.5);
  EXPECT_EQ(src->camera().width_px, 640);
  EXPECT_THAT(src->description(), AllOf(HasSubstr("tum:" + tmp.str()), HasSubstr("4 frames associated from 4 rgb and 5 depth")));
  for (int i = 0; i < 4; ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
    ASSERT_TRUE(f.has_value());
    EXPECT_EQ(f->id, i);
    EXPECT_EQ(f->timestamp.us, fx.t_us[i]);
    EXPECT_FALSE(f->table.has_value());
    EXPECT_TRUE(SameBytes(f->color, fx.color[i]));
    ASSERT_EQ(f->depth.type(), CV_16UC1);
    EXPECT_EQ(f->depth.at<uint16_t>(0, 0), 0);      // no reading stays no reading
    EXPECT_EQ(f->depth.at<uint16_t>(0, 1), 1000);   // 5000 TUM units = 1 m
    EXPECT_EQ(f->depth.at<uint16_t>(0, 2), 1);      // 0.6 mm rounds up
    EXPECT_EQ(f->depth.at<uint16_t>(0, 3), 0);      // 0.4 mm rounds down
    EXPECT_EQ(f->depth.at<uint16_t>(0, 4), 13107);  // 65535 / 5
    EXPECT_EQ(f->depth.at<uint16_t>(100, 100), (5000 + 1000 * i) / 5);
    // Every pixel: round(v / 5) computed in integers.
    cv::Mat want(fx.depth_raw[i].size(), CV_16UC1);
    for (int r = 0; r < want.rows; ++r)
      for (int c = 0; c < want.cols; ++c) want.at<uint16_t>(r, c) = (fx.depth_raw[i].at<uint16_t>(r, c) * 2 + 5) / 10;
    EXPECT_TRUE(SameBytes(f->depth, want));
  }
  GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> end, src->Next());
  EXPECT_FALSE(end.has_value());
  GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> still_end, src->Next());
  EXPECT_FALSE(still_end.has_value());
  EXPECT_THAT(src->Read(4).status(), StatusIs(StatusCode::kOutOfRange, HasSubstr("out of range")));
}

TEST(TumAssociateTest, GreedyBySmallestDifferenceEachUsedOnce) {
  // The depth at 0.018 is nearer rgb 0.030 (0.012) than rgb 0.000 (0.018): it goes to 0.030 and
  // rgb 0.000 stays unmatched, as in associate.py (not "nearest for each rgb").
  EXPECT_THAT(AssociateTimestamps({0.000, 0.030}, {0.018}, 0.02), ElementsAre(Pair(1, 0)));
  EXPECT_THAT(AssociateTimestamps({0.0, 0.01}, {0.005, 0.011}, 0.02), ElementsAre(Pair(0, 0), Pair(1, 1)));
  // Strictly less than max_difference.
  EXPECT_THAT(AssociateTimestamps({0.0}, {0.5}, 0.5), ElementsAre());
  EXPECT_THAT(AssociateTimestamps({0.0}, {0.25}, 0.5), ElementsAre(Pair(0, 0)));
  // Output sorted by the first list; unmatched on both sides dropped.
  EXPECT_THAT(AssociateTimestamps({1.0, 2.0, 3.0, 4.0}, {0.0, 1.001, 2.999, 3.5, 9.0}, 0.02),
              ElementsAre(Pair(0, 1), Pair(2, 2)));
  EXPECT_THAT(AssociateTimestamps({}, {1.0}, 0.02), ElementsAre());
}

TEST(TumListTest, ParsesTimestampsExactly) {
  TempDir tmp;
  const std::string path = (tmp.path() / "rgb.txt").string();
  std::ofstream(path) << "# comment\n\n  # indented comment\n1305031102.175304 rgb/a.png\r\n"
                         "1305031102.2 rgb/b.png\n1305031103 rgb/c.png\n1305031103.00000051 rgb/d.png\n";
  GPOS_ASSERT_OK_AND_ASSIGN(auto list, ReadTumList(path));
  ASSERT_EQ(list.size(), 4u);
  EXPECT_EQ(list[0].t_us, 1305031102175304);
  EXPECT_EQ(list[0].file, "rgb/a.png");
  EXPECT_EQ(list[0].line, 4);
  EXPECT_EQ(list[1].t_us, 1305031102200000);
  EXPECT_EQ(list[2].t_us, 1305031103000000);
  EXPECT_EQ(list[3].t_us, 1305031103000001);  // rounded at the 7th digit
  EXPECT_DOUBLE_EQ(list[0].t_s, 1305031102.175304);
}

class TumErrorTest : public ::testing::Test {
 protected:
  void SetUp() override { fx_ = testing::WriteTumFixture(tmp_.path()); }
  void Append(const std::string& list, const std::string& text) {
    std::ofstream(tmp_.path() / list, std::ios::app) << text;
  }
  TempDir tmp_;
  testing::TumFixture fx_;
};

TEST_F(TumErrorTest, MissingRgbTxt) {
  fs::remove(tmp_.path() / "rgb.txt");
  EXPECT_THAT(TumSource::Open(tmp_.str(), {}).status(),
              StatusIs(StatusCode::kNotFound, HasSubstr(tmp_.str() + "/rgb.txt: file not found")));
  EXPECT_THAT(TumSource::Open(tmp_.str() + "/nope", {}).status(),
              StatusIs(StatusCode::kNotFound, HasSubstr("no such TUM sequence folder")));
}

TEST_F(TumErrorTest, MalformedLine) {
  // Lines 1-3 are comments, 4-7 frames: line 8 is the bad one.
  Append("rgb.txt", "100.200000\n");
  EXPECT_THAT(TumSource::Open(tmp_.str(), {}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(tmp_.str() + "/rgb.txt line 8: expected 'timestamp filename'")));
}

TEST_F(TumErrorTest, TimestampNotANumber) {
  Append("depth.txt", "1e5 depth/x.png\n");
  EXPECT_THAT(TumSource::Open(tmp_.str(), {}).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr(tmp_.str() + "/depth.txt line 9: expected 'timestamp filename'"),
                             HasSubstr("'1e5' is not a timestamp"))));
}

TEST_F(TumErrorTest, NonMonotonicTimestamps) {
  Append("rgb.txt", "100.050000 rgb/100.000000.png\n");
  EXPECT_THAT(TumSource::Open(tmp_.str(), {}).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr(tmp_.str() + "/rgb.txt line 8: non-monotonic timestamp 100.050000"),
                             HasSubstr("strictly increase"))));
}

TEST_F(TumErrorTest, NoAssociations) {
  std::ofstream(tmp_.path() / "depth.txt", std::ios::trunc) << "# depth\n200.0 depth/100.004000.png\n";
  EXPECT_THAT(TumSource::Open(tmp_.str(), {}).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr(tmp_.str() + ": no rgb frame has a depth frame within"),
                             HasSubstr("4 rgb, 1 depth"))));
}

TEST_F(TumErrorTest, MissingImageAndWrongDepthType) {
  fs::remove(tmp_.path() / "rgb" / "100.066000.png");
  EXPECT_THAT(TumSource::Open(tmp_.str(), {}).status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr("rgb/100.066000.png: file not found"),
                                                    HasSubstr("rgb.txt line 6"))));
  cv::imwrite((tmp_.path() / "rgb" / "100.066000.png").string(), fx_.color[2]);
  const std::string depth = (tmp_.path() / "depth" / "100.030000.png").string();
  cv::imwrite(depth, cv::Mat(480, 640, CV_8UC1, cv::Scalar(9)));
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, TumSource::Open(tmp_.str(), {}));
  EXPECT_THAT(src->Read(1).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(depth + ": TUM depth must be CV_16UC1 (5000 units per metre), got CV_8UC1")));
}

TEST_F(TumErrorTest, CameraOptionMustMatchTheImages) {
  TumOptions options;
  options.camera = PinholeCamera::FromFov(320, 240, 60);
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, TumSource::Open(tmp_.str(), options));
  EXPECT_THAT(src->Read(0).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("image is 640x480 but the TUM camera is 320x240")));
  options.max_difference_s = 0;
  EXPECT_THAT(TumSource::Open(tmp_.str(), options).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("max_difference_s must be positive")));
}

}  // namespace
}  // namespace gpos::io
