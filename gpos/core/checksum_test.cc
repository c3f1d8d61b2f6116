#include "gpos/core/checksum.h"

#include <gtest/gtest.h>

#include <fstream>

#include "gpos/testing/status_matchers.h"

namespace gpos {
namespace {

TEST(ChecksumTest, KnownVectors) {
  // FIPS 180-2 test vectors.
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(ChecksumTest, FileMatchesBytesAndMissingFileIsNamed) {
  testing::TempDir dir;
  const std::string p = dir.str() + "/f.bin";
  std::string bytes(200000, 'x');
  bytes[12345] = 'y';
  std::ofstream(p, std::ios::binary) << bytes;
  GPOS_ASSERT_OK_AND_ASSIGN(std::string hex, Sha256File(p));
  EXPECT_EQ(hex, Sha256Hex(bytes));
  EXPECT_THAT(Sha256File(dir.str() + "/nope.bin").status(),
              testing::StatusIs(StatusCode::kNotFound, ::testing::HasSubstr("nope.bin")));
}

}  // namespace
}  // namespace gpos
