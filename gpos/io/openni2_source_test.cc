// gpos/io/openni2_source_test.cc: "openni2:" without a camera is a clear error, never a crash (with a
// camera attached the no-device checks are skipped); the live schemes are built in.
#include "gpos/io/openni2_source.h"

#include "gpos/testing/status_matchers.h"

namespace gpos::io {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::IsSupersetOf;

TEST(OpenNi2SourceTest, NoDeviceIsAClearError) {
  auto src = OpenNi2Source::Open("", OpenNi2Options());
  if (src.ok()) GTEST_SKIP() << "an OpenNI2 device is attached: " << (*src)->description();
  EXPECT_THAT(src.status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr("openni2: no RGB-D device found"),
                                                    HasSubstr("OpenNI2 lists 0 devices"), HasSubstr("udev rule"))));
  // Again: OpenNI2 is initialised once, later opens give the same answer.
  EXPECT_THAT(OpenNi2Source::Open("", OpenNi2Options()).status(), StatusIs(StatusCode::kNotFound, HasSubstr("no RGB-D device")));
}

TEST(OpenNi2SourceTest, OpenFrameSourceNamesTheSpec) {
  auto src = OpenFrameSource("openni2:");
  if (src.ok()) GTEST_SKIP() << "an OpenNI2 device is attached: " << (*src)->description();
  EXPECT_THAT(src.status(), StatusIs(StatusCode::kNotFound, AllOf(HasSubstr("cannot open frame source 'openni2:'"),
                                                                  HasSubstr("openni2: no RGB-D device found"))));
}

TEST(OpenNi2SourceTest, UnknownUriIsNotFoundNamingIt) {
  EXPECT_THAT(OpenFrameSource("openni2:no/such@device").status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr("openni2: cannot open device 'no/such@device'"),
                                                    HasSubstr("OpenNI2 lists"))));
}

TEST(OpenNi2SourceTest, BadOptionsAreInvalidArgument) {
  OpenNi2Options o;
  o.frame_timeout_ms = 0;
  EXPECT_THAT(OpenNi2Source::Open("", o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("frame_timeout_ms must be positive")));
  o = OpenNi2Options();
  o.width = -1;
  EXPECT_THAT(OpenNi2Source::Open("", o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("openni2:")));
}

TEST(OpenNi2SourceTest, LiveSchemesAreBuiltIn) {
  EXPECT_THAT(FrameSourceSchemes(), IsSupersetOf({"openni2", "recording", "tum", "v4l2", "video"}));
  EXPECT_THAT(OpenFrameSource("webcam:0").status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("openni2:"), HasSubstr("v4l2:"), HasSubstr("video:"))));
}

}  // namespace
}  // namespace gpos::io
