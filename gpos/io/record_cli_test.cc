// gpos/io/record_cli_test.cc: smoke tests of `gpos record` (the binary from $GPOS_BIN, set by
// ctest; otherwise ../bin/gpos next to this test): --help, a TUM fixture recorded end to end,
// --frames, --overwrite and failures leaving no output.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "gpos/io/recording.h"
#include "gpos/io/tum_fixture_for_tests.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::io {
namespace {

namespace fs = std::filesystem;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

std::string GposBin() {
  if (const char* env = std::getenv("GPOS_BIN")) return env;
  return (fs::read_symlink("/proc/self/exe").parent_path().parent_path() / "bin" / "gpos").string();
}

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout + stderr
};

RunResult RunGpos(const std::string& args, const fs::path& scratch) {
  const std::string log = (scratch / "cli_output.txt").string();
  const std::string cmd = "'" + GposBin() + "' " + args + " > '" + log + "' 2>&1";
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  r.output = ss.str();
  return r;
}

class RecordCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(GposBin())) << GposBin() << " not found: build target gpos first";
  }
  TempDir tmp_;
};

TEST_F(RecordCliTest, HelpShowsOptionsDefaultsAndExamples) {
  RunResult r = RunGpos("record --help", tmp_.path());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr("--source"), HasSubstr("--out"), HasSubstr("--frames"), HasSubstr("=0"),
                              HasSubstr("--overwrite"),
                              HasSubstr("gpos record --source tum:/data/rgbd_dataset_freiburg1_xyz --out runs/fr1_xyz --frames 300"),
                              HasSubstr("gpos record --source sim:ok_hold --out runs/ok_hold")));
}

TEST_F(RecordCliTest, RecordsATumSequence) {
  const fs::path seq = tmp_.path() / "seq";
  testing::WriteTumFixture(seq);
  const std::string out = (tmp_.path() / "runs" / "rec").string();
  RunResult r = RunGpos("record --source tum:" + seq.string() + " --out " + out, tmp_.path());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr("100%"), HasSubstr("4/4 frames"), HasSubstr("frames/s"),
                              HasSubstr("wrote 4 frames (640x480, colour + depth) to " + out)));
  GPOS_ASSERT_OK_AND_ASSIGN(auto reader, RecordingReader::Open(out));
  EXPECT_EQ(reader->size(), 4u);
  EXPECT_THAT(reader->info().source, AllOf(HasSubstr("tum:" + seq.string()), HasSubstr("identity written")));
  EXPECT_TRUE(reader->info().T_scanner_from_camera.isApprox(Isometry3d::Identity()));
  GPOS_ASSERT_OK_AND_ASSIGN(Frame f, reader->Read(3));
  EXPECT_EQ(f.timestamp.us, 100000);
  EXPECT_EQ(f.depth.at<uint16_t>(0, 1), 1000);

  // Existing output without --overwrite: refused, exit 2, output untouched.
  r = RunGpos("record --source tum:" + seq.string() + " --out " + out + " --frames 2", tmp_.path());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr("error: "), HasSubstr("already exists")));
  GPOS_ASSERT_OK_AND_ASSIGN(auto same, RecordingReader::Open(out));
  EXPECT_EQ(same->size(), 4u);

  // --overwrite --frames 2, and re-recording a recording (bare path).
  r = RunGpos("record --source tum:" + seq.string() + " --out " + out + " --frames 2 --overwrite", tmp_.path());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  GPOS_ASSERT_OK_AND_ASSIGN(auto two, RecordingReader::Open(out));
  EXPECT_EQ(two->size(), 2u);
  const std::string copy = (tmp_.path() / "copy").string();
  r = RunGpos("record --source " + out + " --out " + copy, tmp_.path());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  GPOS_ASSERT_OK_AND_ASSIGN(auto copied, RecordingReader::Open(copy));
  EXPECT_EQ(copied->size(), 2u);
  EXPECT_THAT(copied->info().source, AllOf(HasSubstr("recording:" + out), ::testing::Not(HasSubstr("identity"))));
}

TEST_F(RecordCliTest, FailuresLeaveNoOutput) {
  const std::string out = (tmp_.path() / "rec").string();
  RunResult r = RunGpos("record --source nope:x --out " + out, tmp_.path());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr("error: unknown frame source scheme 'nope:'"), HasSubstr("tum:")));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out + ".partial"));

  // A sequence whose third frame is corrupt: fails mid-way, nothing left behind.
  const fs::path seq = tmp_.path() / "seq";
  testing::WriteTumFixture(seq);
  std::ofstream(seq / "depth" / "100.070000.png", std::ios::trunc) << "\x89PNG broken";
  r = RunGpos("record --source tum:" + seq.string() + " --out " + out, tmp_.path());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("100.070000.png: cannot decode PNG"));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out + ".partial"));

  r = RunGpos("record --out " + out, tmp_.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.output, HasSubstr("--source is required"));
}

}  // namespace
}  // namespace gpos::io
