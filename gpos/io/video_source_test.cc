// gpos/io/video_source_test.cc: "video:" on a small MJPG .avi written here (frames, sizes, ids,
// timestamps, colours, no depth), the spec options (ParseSourceQuery) and the errors of "video:" and
// "v4l2:" without a camera.
#include "gpos/io/video_source.h"

#include <filesystem>
#include <fstream>
#include <opencv2/videoio.hpp>

#include "gpos/testing/status_matchers.h"

namespace gpos::io {
namespace {

using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr int kW = 64, kH = 48, kFrames = 5;
constexpr double kFps = 10;

cv::Scalar FrameColor(int i) {  // BGR, far apart
  static const cv::Scalar colors[kFrames] = {{200, 30, 30}, {30, 200, 30}, {30, 30, 200}, {128, 128, 128}, {20, 90, 160}};
  return colors[i];
}

// `frames` solid-colour frames (FrameColor(i % kFrames)), MJPG in an .avi.
std::string WriteAvi(const TempDir& tmp, int frames = kFrames) {
  const std::string path = (tmp.path() / "clip.avi").string();
  cv::VideoWriter w(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), kFps, cv::Size(kW, kH));
  EXPECT_TRUE(w.isOpened()) << "cannot write " << path;
  for (int i = 0; i < frames; ++i) w.write(cv::Mat(kH, kW, CV_8UC3, FrameColor(i % kFrames)));
  w.release();
  return path;
}

TEST(VideoSourceTest, ReadsAnMjpgFileBack) {
  TempDir tmp;
  const std::string path = WriteAvi(tmp);
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, OpenFrameSource("video:" + path));
  EXPECT_FALSE(src->has_depth());
  EXPECT_FALSE(src->T_scanner_from_camera().has_value());
  EXPECT_EQ(src->frame_count(), kFrames);
  EXPECT_EQ(src->camera().width_px, kW);
  EXPECT_EQ(src->camera().height_px, kH);
  EXPECT_DOUBLE_EQ(src->camera().fx, PinholeCamera::FromFov(kW, kH, 60.0).fx);
  EXPECT_EQ(src->description(), "video:" + path + " (5 frames, 64x48, no depth, intrinsics assumed (hfov 60°))");

  std::vector<Frame> frames;
  while (true) {
    GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
    if (!f) break;
    frames.push_back(std::move(*f));
  }
  ASSERT_EQ(frames.size(), static_cast<size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) {
    SCOPED_TRACE(i);
    const Frame& f = frames[i];
    EXPECT_EQ(f.id, i);
    EXPECT_EQ(f.color.type(), CV_8UC3);
    EXPECT_EQ(f.color.cols, kW);
    EXPECT_EQ(f.color.rows, kH);
    EXPECT_TRUE(f.depth.empty());
    GPOS_EXPECT_OK(ValidateFrame(f, "frame"));
    const cv::Scalar mean = cv::mean(f.color), want = FrameColor(i);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean[c], want[c], 12.0) << "channel " << c;
    if (i > 0) {
      EXPECT_GT(f.timestamp, frames[i - 1].timestamp);
      EXPECT_NEAR(SecondsBetween(frames[i - 1].timestamp, f.timestamp), 1.0 / kFps, 0.005);
    }
  }
  for (int k = 0; k < 2; ++k) {  // stays at the end
    GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
    EXPECT_FALSE(f.has_value());
  }
}

TEST(VideoSourceTest, HfovOptionSetsTheAssumedIntrinsics) {
  TempDir tmp;
  const std::string path = WriteAvi(tmp);
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, OpenFrameSource("video:" + path + "?hfov=90"));
  EXPECT_NEAR(src->camera().fx, kW / 2.0, 1e-9);
  EXPECT_NEAR(src->camera().fy, kW / 2.0, 1e-9);
  EXPECT_THAT(src->description(), HasSubstr("no depth, intrinsics assumed (hfov 90°)"));
}

TEST(VideoSourceTest, FileErrorsNameThePath) {
  TempDir tmp;
  const std::string missing = tmp.str() + "/none.avi";
  EXPECT_THAT(OpenFrameSource("video:" + missing).status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr("cannot open frame source 'video:" + missing + "'"),
                                                    HasSubstr("video:" + missing + ": file not found"))));
  EXPECT_THAT(OpenFrameSource("video:").status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("needs a file")));
  EXPECT_THAT(OpenFrameSource("video:" + tmp.str()).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("is a folder")));
  const std::string junk = tmp.str() + "/junk.avi";
  std::ofstream(junk) << "this is not a video\n";
  EXPECT_THAT(OpenFrameSource("video:" + junk).status(), StatusIs(StatusCode::kDataLoss, HasSubstr(junk)));
}

TEST(VideoSourceTest, TruncatedFileIsDataLossNamingTheFrame) {
  TempDir tmp;
  const std::string path = WriteAvi(tmp, 30);
  // The header (30 frames) and the first frames stay; the rest and the index are gone.
  std::filesystem::resize_file(path, std::filesystem::file_size(path) * 6 / 10);
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, VideoSource::OpenFile(path, VideoOptions()));
  ASSERT_EQ(src->frame_count(), 30);
  int frames = 0;
  Status error;
  while (true) {
    auto f = src->Next();
    if (!f.ok()) {
      error = f.status();
      break;
    }
    ASSERT_TRUE(f->has_value()) << "a truncated file must not end quietly";
    ++frames;
  }
  EXPECT_GT(frames, 0);
  EXPECT_LT(frames, 30);
  EXPECT_THAT(error, StatusIs(StatusCode::kDataLoss,
                              AllOf(HasSubstr("video:" + path + ": frame " + std::to_string(frames) + " cannot be read"),
                                    HasSubstr("says it has 30 frames"))));
}

TEST(VideoSourceTest, BadOptionsAreInvalidArgument) {
  TempDir tmp;
  const std::string path = WriteAvi(tmp);
  struct Case {
    std::string spec, message;
  };
  const Case cases[] = {
      {"video:" + path + "?width=640", "unknown option 'width' (options: hfov)"},
      {"video:" + path + "?hfov=abc", "option hfov=abc is not a number"},
      {"video:" + path + "?hfov=200", "hfov must be in (0, 180) degrees, got 200"},
      {"video:" + path + "?hfov", "expected options as ?key=value&key=value, got 'hfov'"},
      {"video:" + path + "?hfov=70&hfov=80", "option 'hfov' given twice"},
      {"v4l2:0?widht=640", "unknown option 'widht' (options: width, height, fps, hfov)"},
      {"v4l2:0?width=640.5", "option width=640.5 must be a whole number of pixels"},
      {"v4l2:0?fps=-1", "fps must be in [0, 1000]"},
      {"v4l2:0?width=640&", "got ''"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.spec);
    EXPECT_THAT(OpenFrameSource(c.spec).status(),
                StatusIs(StatusCode::kInvalidArgument,
                         AllOf(HasSubstr("cannot open frame source '" + c.spec + "'"), HasSubstr(c.message))));
  }
  VideoOptions o;
  o.width = 320;
  EXPECT_THAT(VideoSource::OpenFile(path, o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("apply to cameras only")));
}

TEST(VideoSourceTest, ParseSourceQuerySplitsTargetAndOptions) {
  GPOS_ASSERT_OK_AND_ASSIGN(SourceQuery q, ParseSourceQuery("/dev/video0?width=640&fps=30", {"width", "fps"}));
  EXPECT_EQ(q.target, "/dev/video0");
  EXPECT_EQ(q.options.size(), 2u);
  EXPECT_EQ(q.options.at("width"), "640");
  GPOS_ASSERT_OK_AND_ASSIGN(double fps, q.Number("fps", 0));
  EXPECT_EQ(fps, 30);
  GPOS_ASSERT_OK_AND_ASSIGN(double height, q.Number("height", 480));
  EXPECT_EQ(height, 480);  // absent: the fallback
  GPOS_ASSERT_OK_AND_ASSIGN(SourceQuery bare, ParseSourceQuery("/data/a.avi", {}));
  EXPECT_EQ(bare.target, "/data/a.avi");
  EXPECT_TRUE(bare.options.empty());
  EXPECT_THAT(ParseSourceQuery("x?=1", {"a"}).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("'x?=1'")));
  EXPECT_THAT(ParseSourceQuery("x?a=1", {}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("unknown option 'a' (options: none)")));
  GPOS_ASSERT_OK_AND_ASSIGN(SourceQuery odd, ParseSourceQuery("x?a=inf", {"a"}));
  EXPECT_THAT(odd.Number("a", 0).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("a=inf is not a number")));
}

TEST(VideoSourceTest, CameraErrorsWithoutACamera) {
  EXPECT_THAT(OpenFrameSource("v4l2:/dev/video99").status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr("cannot open frame source 'v4l2:/dev/video99'"),
                                                    HasSubstr("v4l2:/dev/video99: no such device"))));
  EXPECT_THAT(OpenFrameSource("v4l2:99").status(),
              StatusIs(StatusCode::kNotFound, HasSubstr("v4l2:/dev/video99: no such device")));
  EXPECT_THAT(OpenFrameSource("v4l2:").status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("needs a device")));
  TempDir tmp;
  EXPECT_THAT(OpenFrameSource("v4l2:" + tmp.str()).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("not a device file")));
  // A character device that is no camera: V4L2 refuses it, no crash.
  auto null_dev = OpenFrameSource("v4l2:/dev/null");
  EXPECT_FALSE(null_dev.ok());
  EXPECT_THAT(null_dev.status().message(), HasSubstr("v4l2:/dev/null"));
}

}  // namespace
}  // namespace gpos::io
