// gpos/io/recording_test.cc: RecordingWriter/RecordingReader round trip (bit for bit), the
// .partial rule, and every rejected input with its code and a message naming file and problem.
#include "gpos/io/recording.h"

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "gpos/io/image_io.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::io {
namespace {

namespace fs = std::filesystem;
using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr int kW = 37;  // odd sizes on purpose
constexpr int kH = 23;

RecordingInfo TestInfo(bool has_truth = false) {
  RecordingInfo info;
  info.camera = PinholeCamera::FromFov(kW, kH, 70.0);
  info.camera.distortion.k1 = -0.1;
  info.T_scanner_from_camera = MakeIsometry(
      Eigen::AngleAxisd(0.3, Vec3d(1, 2, 3).normalized()).toRotationMatrix(), Vec3d(0.1234, -2.5, 3.0));
  info.source = "unit test";
  info.has_truth = has_truth;
  return info;
}

// Frames with random colour and depth (including 0 and 65535), ids 10, 11, 13, ... and
// timestamps 1000, 1300, 1400, ... µs.
std::vector<Frame> TestFrames(int n, bool with_depth = true, int seed = 7767517) {
  cv::RNG rng(seed);
  std::vector<Frame> frames;
  const int64_t ids[] = {10, 11, 13, 20, 21, 22, 30, 31};
  const int64_t t_us[] = {1000, 1300, 1400, 2000, 2001, 5000, 5500, 9000};
  for (int k = 0; k < n; ++k) {
    Frame f;
    f.id = ids[k];
    f.timestamp = Timestamp{t_us[k]};
    f.color.create(kH, kW, CV_8UC3);
    rng.fill(f.color, cv::RNG::UNIFORM, 0, 256);
    if (with_depth) {
      f.depth.create(kH, kW, CV_16UC1);
      rng.fill(f.depth, cv::RNG::UNIFORM, 0, 65536);
      f.depth.at<uint16_t>(0, 0) = 0;
      f.depth.at<uint16_t>(kH - 1, kW - 1) = 65535;
    }
    if (k % 2 == 0) f.table = TableState{-1234.5678901 + k, 812.25 + 0.1 * k};
    frames.push_back(f);
  }
  return frames;
}

Json TruthFor(const Frame& f) {
  return Json{{"id", f.id}, {"ok_sign", f.id % 2 == 0}, {"ring_px", {1.5 + f.id, 2.25}}};
}

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.size() != b.size()) return false;
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a.ptr(r), b.ptr(r), a.cols * a.elemSize()) != 0) return false;
  return true;
}

Status WriteRecording(const std::string& dir, const std::vector<Frame>& frames, bool has_truth = false) {
  GPOS_ASSIGN_OR_RETURN(auto w, RecordingWriter::Create(dir, TestInfo(has_truth), /*overwrite=*/false));
  for (const Frame& f : frames) {
    Json truth = TruthFor(f);
    GPOS_RETURN_IF_ERROR(w->Append(f, has_truth ? &truth : nullptr));
  }
  return w->Finish();
}

std::vector<std::string> ReadLines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

void WriteLines(const std::string& path, const std::vector<std::string>& lines) {
  std::ofstream out(path, std::ios::trunc);
  for (const auto& l : lines) out << l << "\n";
}

class RecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (tmp_.path() / "rec").string();
    frames_ = TestFrames(5);
    GPOS_ASSERT_OK(WriteRecording(dir_, frames_, /*has_truth=*/true));
  }
  TempDir tmp_;
  std::string dir_;
  std::vector<Frame> frames_;
};

TEST_F(RecordingTest, RoundTripIsBitForBit) {
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(dir_));
  ASSERT_EQ(reader->size(), frames_.size());
  EXPECT_TRUE(reader->has_depth());
  EXPECT_TRUE(reader->info().has_truth);
  EXPECT_EQ(reader->info().source, "unit test");
  EXPECT_TRUE(std::regex_match(reader->created_utc(), std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)")))
      << reader->created_utc();
  const RecordingInfo want = TestInfo();
  const PinholeCamera& cam = reader->info().camera;
  EXPECT_EQ(cam.width_px, kW);
  EXPECT_EQ(cam.height_px, kH);
  EXPECT_EQ(cam.fx, want.camera.fx);
  EXPECT_EQ(cam.cy, want.camera.cy);
  EXPECT_EQ(cam.distortion.k1, -0.1);
  EXPECT_TRUE(reader->info().T_scanner_from_camera.isApprox(want.T_scanner_from_camera, 1e-12));
  for (size_t i = 0; i < frames_.size(); ++i) {
    SCOPED_TRACE("frame index " + std::to_string(i));
    GPOS_ASSERT_OK_AND_ASSIGN(Frame f, reader->Read(i));
    EXPECT_EQ(f.id, frames_[i].id);
    EXPECT_EQ(f.timestamp.us, frames_[i].timestamp.us);
    EXPECT_TRUE(SameBytes(f.color, frames_[i].color));
    EXPECT_TRUE(SameBytes(f.depth, frames_[i].depth));
    ASSERT_EQ(f.table.has_value(), frames_[i].table.has_value());
    if (f.table) {
      EXPECT_EQ(f.table->position_mm, frames_[i].table->position_mm);  // exact, not approximate
      EXPECT_EQ(f.table->height_mm, frames_[i].table->height_mm);
    }
    GPOS_ASSERT_OK_AND_ASSIGN(Json truth, reader->ReadTruth(i));
    EXPECT_EQ(truth, TruthFor(frames_[i]));
  }
  EXPECT_THAT(reader->Read(frames_.size()).status(), StatusIs(StatusCode::kOutOfRange, HasSubstr("out of range")));
}

TEST_F(RecordingTest, FilesFollowTheDocumentedLayout) {
  GPOS_ASSERT_OK_AND_ASSIGN(Json meta, ReadJsonFile(dir_ + "/recording.json"));
  EXPECT_EQ(meta["format"], "gpos-recording");
  EXPECT_EQ(meta["version"], 1);
  EXPECT_EQ(meta["frame_count"], 5);
  EXPECT_EQ(meta["has_depth"], true);
  EXPECT_EQ(meta["has_truth"], true);
  EXPECT_EQ(meta["depth_unit"], "mm");
  EXPECT_NEAR(meta["T_scanner_camera"][1][3].get<double>(), -2500.0, 1e-9);  // millimetres
  EXPECT_EQ(meta["camera"]["width"], kW);
  const auto lines = ReadLines(dir_ + "/frames.jsonl");
  ASSERT_EQ(lines.size(), 5u);
  Json l0 = Json::parse(lines[0]);
  EXPECT_EQ(l0["id"], 10);
  EXPECT_EQ(l0["t_us"], 1000);
  EXPECT_EQ(l0["color"], "color/000000.png");
  EXPECT_EQ(l0["depth"], "depth/000000.png");
  EXPECT_EQ(l0["table"]["position_mm"], -1234.5678901);
  EXPECT_TRUE(Json::parse(lines[1])["table"].is_null());
  EXPECT_EQ(ReadLines(dir_ + "/truth.jsonl").size(), 5u);
  EXPECT_FALSE(fs::exists(dir_ + ".partial"));
}

TEST(RecordingWriterTest, ColourOnlyFramesAndMissingDepthPerFrame) {
  TempDir tmp;
  const std::string dir = (tmp.path() / "rgb_only").string();
  GPOS_ASSERT_OK(WriteRecording(dir, TestFrames(3, /*with_depth=*/false)));
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(dir));
  EXPECT_FALSE(reader->has_depth());
  GPOS_ASSERT_OK_AND_ASSIGN(Frame f, reader->Read(2));
  EXPECT_FALSE(f.has_depth());
  EXPECT_THAT(reader->ReadTruth(0).status(), StatusIs(StatusCode::kFailedPrecondition, HasSubstr("no truth")));

  // One frame without depth in a depth recording: "depth": null on that line.
  const std::string mixed = (tmp.path() / "mixed").string();
  auto frames = TestFrames(3);
  frames[1].depth.release();
  GPOS_ASSERT_OK(WriteRecording(mixed, frames));
  GPOS_ASSERT_OK_AND_ASSIGN(auto r2, RecordingReader::Open(mixed));
  EXPECT_TRUE(r2->has_depth());
  GPOS_ASSERT_OK_AND_ASSIGN(Frame f1, r2->Read(1));
  EXPECT_FALSE(f1.has_depth());
  GPOS_ASSERT_OK_AND_ASSIGN(Frame f2, r2->Read(2));
  EXPECT_TRUE(SameBytes(f2.depth, frames[2].depth));
}

TEST(RecordingWriterTest, WritesIntoPartialAndRenamesOnlyOnFinish) {
  TempDir tmp;
  const std::string dir = (tmp.path() / "runs" / "rec").string();  // parent created on demand
  GPOS_ASSERT_OK_AND_ASSIGN(auto w, RecordingWriter::Create(dir + "/", TestInfo(), false));
  EXPECT_EQ(w->dir(), dir);
  EXPECT_EQ(w->partial_dir(), dir + ".partial");
  for (const Frame& f : TestFrames(3)) GPOS_ASSERT_OK(w->Append(f));
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_TRUE(fs::exists(dir + ".partial/frames.jsonl"));
  EXPECT_TRUE(fs::exists(dir + ".partial/color/000002.png"));
  EXPECT_FALSE(fs::exists(dir + ".partial/recording.json"));
  GPOS_ASSERT_OK(w->Finish());
  EXPECT_TRUE(fs::exists(dir + "/recording.json"));
  EXPECT_FALSE(fs::exists(dir + ".partial"));
  EXPECT_THAT(w->Finish(), StatusIs(StatusCode::kFailedPrecondition, HasSubstr("twice")));
  EXPECT_THAT(w->Append(TestFrames(1)[0]), StatusIs(StatusCode::kFailedPrecondition, HasSubstr("after Finish")));
}

TEST(RecordingWriterTest, NonUtf8SourceTextIsReplacedNotThrown) {
  TempDir tmp;
  const std::string dir = (tmp.path() / "rec").string();
  RecordingInfo info = TestInfo();
  info.source = "tum:/data/caf\xe9";  // Latin-1 path
  GPOS_ASSERT_OK_AND_ASSIGN(auto w, RecordingWriter::Create(dir, info, false));
  GPOS_ASSERT_OK(w->Append(TestFrames(1)[0]));
  GPOS_ASSERT_OK(w->Finish());
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(dir));
  EXPECT_EQ(reader->info().source, "tum:/data/caf\xef\xbf\xbd");  // U+FFFD
}

TEST(RecordingWriterTest, AbandonedWriterLeavesNothing) {
  TempDir tmp;
  const std::string dir = (tmp.path() / "rec").string();
  {
    GPOS_ASSERT_OK_AND_ASSIGN(auto w, RecordingWriter::Create(dir, TestInfo(), false));
    GPOS_ASSERT_OK(w->Append(TestFrames(1)[0]));
    EXPECT_TRUE(fs::exists(dir + ".partial"));
  }
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_FALSE(fs::exists(dir + ".partial"));
}

TEST(RecordingWriterTest, StalePartialFromACrashIsReplaced) {
  TempDir tmp;
  const std::string dir = (tmp.path() / "rec").string();
  fs::create_directories(dir + ".partial/color");
  std::ofstream(dir + ".partial/color/000099.png") << "junk";
  GPOS_ASSERT_OK(WriteRecording(dir, TestFrames(2)));
  EXPECT_FALSE(fs::exists(dir + "/color/000099.png"));
}

TEST(RecordingWriterTest, ExistingFolderNeedsOverwriteAndIsReplacedOnlyAtFinish) {
  TempDir tmp;
  const std::string dir = (tmp.path() / "rec").string();
  GPOS_ASSERT_OK(WriteRecording(dir, TestFrames(2)));
  EXPECT_THAT(RecordingWriter::Create(dir, TestInfo(), false).status(),
              StatusIs(StatusCode::kAlreadyExists, AllOf(HasSubstr(dir), HasSubstr("already exists"))));
  {
    // Abandoned overwrite: the old recording survives.
    GPOS_ASSERT_OK_AND_ASSIGN(auto w, RecordingWriter::Create(dir, TestInfo(), true));
    GPOS_ASSERT_OK(w->Append(TestFrames(4)[0]));
  }
  GPOS_ASSERT_OK_AND_ASSIGN(auto old_reader, RecordingReader::Open(dir));
  EXPECT_EQ(old_reader->size(), 2u);
  GPOS_ASSERT_OK_AND_ASSIGN(auto w, RecordingWriter::Create(dir, TestInfo(), true));
  for (const Frame& f : TestFrames(4)) GPOS_ASSERT_OK(w->Append(f));
  GPOS_ASSERT_OK_AND_ASSIGN(auto still_old, RecordingReader::Open(dir));
  EXPECT_EQ(still_old->size(), 2u);
  GPOS_ASSERT_OK(w->Finish());
  GPOS_ASSERT_OK_AND_ASSIGN(auto new_reader, RecordingReader::Open(dir));
  EXPECT_EQ(new_reader->size(), 4u);
  EXPECT_FALSE(fs::exists(dir + ".replaced"));
}

TEST(RecordingWriterTest, RefusesToOverwriteAFolderThatIsNotARecording) {
  TempDir tmp;
  std::ofstream(tmp.path() / "precious.txt") << "do not delete";
  EXPECT_THAT(RecordingWriter::Create(tmp.str(), TestInfo(), true).status(),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("not a gpos recording")));
  EXPECT_THAT(RecordingWriter::Create(".", TestInfo(), true).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("must name a recording folder")));
  EXPECT_TRUE(fs::exists(tmp.path() / "precious.txt"));
}

TEST(RecordingWriterTest, RejectsBadFramesWithClearErrorsAndStaysUsable) {
  TempDir tmp;
  const std::string dir = (tmp.path() / "rec").string();
  GPOS_ASSERT_OK_AND_ASSIGN(auto w, RecordingWriter::Create(dir, TestInfo(), false));
  auto frames = TestFrames(4);
  GPOS_ASSERT_OK(w->Append(frames[1]));  // id 11, t 1300

  Frame earlier = frames[2];
  earlier.timestamp = Timestamp{1200};
  EXPECT_THAT(w->Append(earlier), StatusIs(StatusCode::kInvalidArgument,
                                           AllOf(HasSubstr("frame 13"), HasSubstr(dir),
                                                 HasSubstr("non-monotonic timestamp: t_us 1200 after 1300"))));
  Frame same_time = frames[2];
  same_time.timestamp = Timestamp{1300};
  EXPECT_THAT(w->Append(same_time), StatusIs(StatusCode::kInvalidArgument, HasSubstr("non-monotonic")));
  Frame old_id = frames[2];
  old_id.id = 11;
  EXPECT_THAT(w->Append(old_id), StatusIs(StatusCode::kInvalidArgument,
                                          HasSubstr("frame id 11 is not greater than the previous id 11")));

  Frame gray = frames[2];
  gray.color = cv::Mat(kH, kW, CV_8UC1, cv::Scalar(5));
  EXPECT_THAT(w->Append(gray), StatusIs(StatusCode::kInvalidArgument, HasSubstr("must be CV_8UC3, got CV_8UC1")));
  Frame float_depth = frames[2];
  float_depth.depth = cv::Mat(kH, kW, CV_32FC1, cv::Scalar(1.5));
  EXPECT_THAT(w->Append(float_depth),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("must be CV_16UC1 (millimetres), got CV_32FC1")));
  Frame byte_depth = frames[2];
  byte_depth.depth = cv::Mat(kH, kW, CV_8UC1, cv::Scalar(1));
  EXPECT_THAT(w->Append(byte_depth), StatusIs(StatusCode::kInvalidArgument, HasSubstr("got CV_8UC1")));
  Frame small_depth = frames[2];
  small_depth.depth = cv::Mat(kH - 1, kW, CV_16UC1, cv::Scalar(1));
  EXPECT_THAT(w->Append(small_depth), StatusIs(StatusCode::kInvalidArgument, HasSubstr("depth is 37x22")));
  Frame big = frames[2];
  big.color = cv::Mat(kH * 2, kW * 2, CV_8UC3, cv::Scalar(1, 2, 3));
  big.depth.release();
  EXPECT_THAT(w->Append(big), StatusIs(StatusCode::kInvalidArgument,
                                       HasSubstr("colour is 74x46 but the camera is 37x23")));
  Json truth = TruthFor(frames[2]);
  EXPECT_THAT(w->Append(frames[2], &truth),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("has_truth = false")));

  GPOS_ASSERT_OK(w->Append(frames[2]));  // nothing above was written
  GPOS_ASSERT_OK(w->Finish());
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(dir));
  EXPECT_EQ(reader->size(), 2u);
}

TEST(RecordingWriterTest, ChecksTruthAgainstFrameIds) {
  TempDir tmp;
  GPOS_ASSERT_OK_AND_ASSIGN(auto w, RecordingWriter::Create((tmp.path() / "rec").string(), TestInfo(true), false));
  auto frames = TestFrames(3);
  EXPECT_THAT(w->Append(frames[0]), StatusIs(StatusCode::kInvalidArgument, HasSubstr("none was given")));
  Json wrong_id = {{"id", 99}};
  EXPECT_THAT(w->Append(frames[0], &wrong_id),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("truth \"id\" is 99, expected the frame id 10")));
  Json not_object = Json::array({1, 2});
  EXPECT_THAT(w->Append(frames[0], &not_object), StatusIs(StatusCode::kInvalidArgument, HasSubstr("JSON object")));
  Json no_id = {{"gesture", "ok"}};
  GPOS_ASSERT_OK(w->Append(frames[0], &no_id));  // "id" is added
  GPOS_ASSERT_OK(w->Finish());
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open((tmp.path() / "rec").string()));
  GPOS_ASSERT_OK_AND_ASSIGN(Json t, reader->ReadTruth(0));
  EXPECT_EQ(t, (Json{{"gesture", "ok"}, {"id", 10}}));
}

// --- Reader errors: each corrupts one thing of a valid recording. ---

TEST_F(RecordingTest, MissingRecordingJson) {
  fs::remove(dir_ + "/recording.json");
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr(dir_ + "/recording.json"), HasSubstr("file not found"))));
  EXPECT_THAT(RecordingReader::Open(dir_ + "_nope").status(),
              StatusIs(StatusCode::kNotFound, HasSubstr("no such recording folder")));
}

TEST_F(RecordingTest, MissingFrameFile) {
  fs::remove(dir_ + "/color/000002.png");
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr(dir_ + "/color/000002.png: file not found"),
                                                    HasSubstr("frames.jsonl line 3"))));
}

TEST_F(RecordingTest, FrameFileDeletedAfterOpen) {
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(dir_));
  fs::remove(dir_ + "/depth/000001.png");
  EXPECT_THAT(reader->Read(1).status(),
              StatusIs(StatusCode::kNotFound, HasSubstr(dir_ + "/depth/000001.png: file not found")));
}

TEST_F(RecordingTest, TruncatedPng) {
  const std::string path = dir_ + "/depth/000003.png";
  fs::resize_file(path, fs::file_size(path) / 2);
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(dir_));
  EXPECT_THAT(reader->Read(3).status(),
              StatusIs(StatusCode::kDataLoss, HasSubstr(path + ": cannot decode PNG (truncated or corrupt)")));
  GPOS_EXPECT_OK(reader->Read(2));
}

TEST_F(RecordingTest, DepthSavedAs8Bit) {
  const std::string path = dir_ + "/depth/000001.png";
  ASSERT_TRUE(cv::imwrite(path, cv::Mat(kH, kW, CV_8UC1, cv::Scalar(200))));
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(dir_));
  EXPECT_THAT(reader->Read(1).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr(path + ": depth must be CV_16UC1 (millimetres), got CV_8UC1")));
}

TEST_F(RecordingTest, DepthOfWrongSize) {
  const std::string path = dir_ + "/depth/000004.png";
  ASSERT_TRUE(cv::imwrite(path, cv::Mat(10, 12, CV_16UC1, cv::Scalar(1000))));
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(dir_));
  EXPECT_THAT(reader->Read(4).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr(path + ": image is 12x10 but the camera in"), HasSubstr("is 37x23"))));
}

TEST_F(RecordingTest, ColourNot8BitBgr) {
  const std::string path = dir_ + "/color/000000.png";
  ASSERT_TRUE(cv::imwrite(path, cv::Mat(kH, kW, CV_8UC1, cv::Scalar(7))));
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(dir_));
  EXPECT_THAT(reader->Read(0).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(path + ": colour must be CV_8UC3 (8-bit BGR), got CV_8UC1")));
}

TEST_F(RecordingTest, NonMonotonicTimestampInFramesJsonl) {
  const std::string path = dir_ + "/frames.jsonl";
  auto lines = ReadLines(path);
  Json l = Json::parse(lines[2]);  // line 3 follows t_us 1300
  l["t_us"] = 1200;
  lines[2] = l.dump();
  WriteLines(path, lines);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("non-monotonic timestamp at line 3 of " + path + ": 1200 after 1300")));
}

TEST_F(RecordingTest, NonIncreasingIdInFramesJsonl) {
  const std::string path = dir_ + "/frames.jsonl";
  auto lines = ReadLines(path);
  Json l = Json::parse(lines[1]);
  l["id"] = 10;
  lines[1] = l.dump();
  WriteLines(path, lines);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr(path + " line 2"), HasSubstr("frame id 10 is not greater than the previous id 10"))));
}

TEST_F(RecordingTest, FrameCountMismatch) {
  const std::string path = dir_ + "/frames.jsonl";
  auto lines = ReadLines(path);
  lines.pop_back();
  WriteLines(path, lines);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr(path + ": has 4 frames but " + dir_ + "/recording.json says frame_count 5"))));
}

TEST_F(RecordingTest, MalformedJsonLine) {
  const std::string path = dir_ + "/frames.jsonl";
  auto lines = ReadLines(path);
  lines[1] = "{\"id\": 11, \"t_us\": ";
  WriteLines(path, lines);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(path + " line 2: malformed JSON")));
}

TEST_F(RecordingTest, MissingKeyAndWrongTypesInFramesJsonl) {
  const std::string path = dir_ + "/frames.jsonl";
  auto lines = ReadLines(path);
  Json l = Json::parse(lines[0]);
  l["t_us"] = 1000.5;
  lines[0] = l.dump();
  WriteLines(path, lines);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(path + " line 1: \"t_us\" must be an integer, got 1000.5")));
  l.erase("t_us");
  lines[0] = l.dump();
  WriteLines(path, lines);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(path + " line 1: missing key \"t_us\"")));
  l["t_us"] = 1000;
  l["color"] = "../../etc/passwd";
  lines[0] = l.dump();
  WriteLines(path, lines);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("leaves the recording folder")));
}

TEST_F(RecordingTest, BadRecordingJson) {
  const std::string path = dir_ + "/recording.json";
  GPOS_ASSERT_OK_AND_ASSIGN(Json meta, ReadJsonFile(path));
  Json bad = meta;
  bad["format"] = "something-else";
  GPOS_ASSERT_OK(WriteJsonFile(path, bad));
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(path + ": \"format\" must be \"gpos-recording\"")));
  bad = meta;
  bad["version"] = 2;
  GPOS_ASSERT_OK(WriteJsonFile(path, bad));
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(path + ": unsupported version 2")));
  bad = meta;
  bad["camera"].erase("fx");
  GPOS_ASSERT_OK(WriteJsonFile(path, bad));
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr(path + ": camera"), HasSubstr("\"fx\""))));
  bad = meta;
  bad["T_scanner_camera"][0][0] = 2.0;
  GPOS_ASSERT_OK(WriteJsonFile(path, bad));
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr(path + ": T_scanner_camera"), HasSubstr("orthonormal"))));
  std::ofstream(path, std::ios::trunc) << "{\"format\": ";
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr(path), HasSubstr("not valid JSON"))));
}

TEST_F(RecordingTest, TruthLineCountAndIdMismatch) {
  const std::string path = dir_ + "/truth.jsonl";
  auto lines = ReadLines(path);
  auto fewer = lines;
  fewer.pop_back();
  WriteLines(path, fewer);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(path + ": has 4 lines but")));
  std::swap(lines[0], lines[1]);
  WriteLines(path, lines);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr(path + " line 1: \"id\" is 11 but frames.jsonl has frame id 10")));
  fs::remove(path);
  EXPECT_THAT(RecordingReader::Open(dir_).status(),
              StatusIs(StatusCode::kNotFound, HasSubstr(path + ": file not found")));
}

TEST(ImageIoTest, ReadPngErrorsAndWritePngRejectsUnsupportedTypes) {
  TempDir tmp;
  const std::string junk = (tmp.path() / "junk.png").string();
  std::ofstream(junk) << "not a png at all";
  EXPECT_THAT(ReadPng(junk).status(), StatusIs(StatusCode::kDataLoss, HasSubstr(junk + ": cannot decode PNG")));
  EXPECT_THAT(ReadPng(junk + "x").status(), StatusIs(StatusCode::kNotFound, HasSubstr("file not found")));
  EXPECT_THAT(WritePng(junk, cv::Mat(2, 2, CV_32FC1)), StatusIs(StatusCode::kInvalidArgument, HasSubstr("CV_32FC1")));
}

}  // namespace
}  // namespace gpos::io
