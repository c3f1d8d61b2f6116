// gpos/io/frame_source_test.cc: OpenFrameSource on each built-in scheme, bare paths, a registered
// scheme and unknown schemes; RecordingSource end of stream and truth.
#include "gpos/io/frame_source.h"

#include <filesystem>

#include "gpos/io/tum_fixture_for_tests.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::io {
namespace {

using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::Contains;
using ::testing::HasSubstr;

// A 3-frame recording with truth in dir.
Status MakeRecording(const std::string& dir) {
  RecordingInfo info;
  info.camera = PinholeCamera::FromFov(16, 12, 60);
  info.source = "frame_source_test";
  info.has_truth = true;
  GPOS_ASSIGN_OR_RETURN(auto w, RecordingWriter::Create(dir, info, false));
  for (int i = 0; i < 3; ++i) {
    Frame f;
    f.id = i;
    f.timestamp = Timestamp{1000 * i};
    f.color = cv::Mat(12, 16, CV_8UC3, cv::Scalar(i, 2 * i, 3 * i));
    f.depth = cv::Mat(12, 16, CV_16UC1, cv::Scalar(1000 + i));
    Json truth = {{"id", i}, {"label", "frame" + std::to_string(i)}};
    GPOS_RETURN_IF_ERROR(w->Append(f, &truth));
  }
  return w->Finish();
}

Status Drain(FrameSource& src, int* count) {
  *count = 0;
  while (true) {
    GPOS_ASSIGN_OR_RETURN(std::optional<Frame> f, src.Next());
    if (!f) return OkStatus();
    ++*count;
  }
}

TEST(OpenFrameSourceTest, RecordingSchemeAndBarePath) {
  TempDir tmp;
  const std::string dir = (tmp.path() / "rec").string();
  GPOS_ASSERT_OK(MakeRecording(dir));
  for (const std::string& spec : {"recording:" + dir, dir, dir + "/"}) {
    SCOPED_TRACE(spec);
    GPOS_ASSERT_OK_AND_ASSIGN(auto src, OpenFrameSource(spec));
    EXPECT_EQ(src->description(), "recording:" + dir + " (3 frames)");
    EXPECT_EQ(src->camera().width_px, 16);
    ASSERT_TRUE(src->T_scanner_from_camera().has_value());
    EXPECT_TRUE(src->T_scanner_from_camera()->isApprox(Isometry3d::Identity()));
    EXPECT_TRUE(src->has_depth());
    EXPECT_EQ(src->frame_count(), 3);
    EXPECT_TRUE(src->has_truth());
    int n = 0;
    GPOS_ASSERT_OK(Drain(*src, &n));
    EXPECT_EQ(n, 3);
  }
}

TEST(OpenFrameSourceTest, RecordingSourceGivesTruthPerFrameAndStaysAtEnd) {
  TempDir tmp;
  const std::string dir = (tmp.path() / "rec").string();
  GPOS_ASSERT_OK(MakeRecording(dir));
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, RecordingSource::Open(dir));
  EXPECT_FALSE(src->TruthForLastFrame().has_value());
  for (int i = 0; i < 3; ++i) {
    GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
    ASSERT_TRUE(f.has_value());
    EXPECT_EQ(f->id, i);
    EXPECT_EQ(f->depth.at<uint16_t>(0, 0), 1000 + i);
    ASSERT_TRUE(src->TruthForLastFrame().has_value());
    EXPECT_EQ((*src->TruthForLastFrame())["label"], "frame" + std::to_string(i));
  }
  for (int k = 0; k < 2; ++k) {
    GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
    EXPECT_FALSE(f.has_value());
    EXPECT_FALSE(src->TruthForLastFrame().has_value());
  }
}

TEST(OpenFrameSourceTest, TumScheme) {
  TempDir tmp;
  testing::WriteTumFixture(tmp.path());
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, OpenFrameSource("tum:" + tmp.str()));
  EXPECT_THAT(src->description(), HasSubstr("tum:" + tmp.str()));
  EXPECT_FALSE(src->T_scanner_from_camera().has_value());
  EXPECT_TRUE(src->has_depth());
  EXPECT_FALSE(src->has_truth());
  int n = 0;
  GPOS_ASSERT_OK(Drain(*src, &n));
  EXPECT_EQ(n, 4);
}

TEST(OpenFrameSourceTest, ErrorsNameTheSpecAndKeepTheCode) {
  TempDir tmp;
  EXPECT_THAT(OpenFrameSource("tum:" + tmp.str()).status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr("cannot open frame source 'tum:" + tmp.str() + "'"),
                                                    HasSubstr("rgb.txt: file not found"))));
  EXPECT_THAT(OpenFrameSource("recording:" + tmp.str() + "/none").status(),
              StatusIs(StatusCode::kNotFound, HasSubstr("no such recording folder")));
}

TEST(OpenFrameSourceTest, UnknownSchemeListsTheKnownOnes) {
  EXPECT_THAT(OpenFrameSource("webcam:0").status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr("unknown frame source scheme 'webcam:'"), HasSubstr("recording:"), HasSubstr("tum:"))));
  TempDir tmp;
  EXPECT_THAT(OpenFrameSource(tmp.str()).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("no recording.json")));
  EXPECT_THAT(OpenFrameSource("").status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("empty frame source")));
}

// A source made up in the test, as gpos_sim registers "sim:".
class CountingSource : public FrameSource {
 public:
  explicit CountingSource(int n) : n_(n) { camera_ = PinholeCamera::FromFov(8, 6, 60); }
  StatusOr<std::optional<Frame>> Next() override {
    if (i_ >= n_) return std::optional<Frame>();
    Frame f;
    f.id = i_;
    f.timestamp = Timestamp{i_ * 33333};
    f.color = cv::Mat(6, 8, CV_8UC3, cv::Scalar::all(i_));
    ++i_;
    return std::optional<Frame>(f);
  }
  const PinholeCamera& camera() const override { return camera_; }
  std::optional<Isometry3d> T_scanner_from_camera() const override { return std::nullopt; }
  std::string description() const override { return "fake:" + std::to_string(n_); }
  bool has_depth() const override { return false; }

 private:
  PinholeCamera camera_;
  int n_, i_ = 0;
};

TEST(OpenFrameSourceTest, RegisteredSchemeIsUsedAndListed) {
  RegisterFrameSourceScheme("fake", [](const std::string& rest) -> StatusOr<std::unique_ptr<FrameSource>> {
    if (rest.empty()) return InvalidArgumentError("fake: needs a frame count");
    return std::unique_ptr<FrameSource>(new CountingSource(std::stoi(rest)));
  });
  EXPECT_THAT(FrameSourceSchemes(), Contains("fake"));
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, OpenFrameSource("fake:5"));
  EXPECT_EQ(src->description(), "fake:5");
  EXPECT_FALSE(src->frame_count().has_value());  // default of the optional extras
  int n = 0;
  GPOS_ASSERT_OK(Drain(*src, &n));
  EXPECT_EQ(n, 5);
  EXPECT_THAT(OpenFrameSource("fake:").status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("cannot open frame source 'fake:': fake: needs")));
  EXPECT_THAT(OpenFrameSource("webcam:0").status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("fake:")));
}

}  // namespace
}  // namespace gpos::io
