// gpos/io/tum_fixture_for_tests.h: writes a tiny TUM RGB-D sequence into a folder, for tests only
// (header-only, so it stays out of the gpos_io library).
//
//   4 rgb frames at 100.000, 100.033, 100.066, 100.100 s; 5 depth maps at 100.004, 100.030,
//   100.070, 100.098 and 100.500 s (the last is unmatched); comment lines in both lists;
//   640x480 (TUM's default camera). Depth pixel (0,0) = 0, (1,0) = 5000 (1 m), (2,0) = 3,
//   (3,0) = 2, (4,0) = 65535, the rest seeded random.
#pragma once

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

namespace gpos::io::testing {

struct TumFixture {
  std::vector<cv::Mat> color;      // CV_8UC3 as written, per associated frame
  std::vector<cv::Mat> depth_raw;  // CV_16UC1 TUM units, per associated frame
  std::vector<int64_t> t_us;       // expected timestamps relative to the first frame
};

inline TumFixture WriteTumFixture(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  const std::vector<std::string> rgb_t = {"100.000000", "100.033000", "100.066000", "100.100000"};
  const std::vector<std::string> depth_t = {"100.004000", "100.030000", "100.070000", "100.098000", "100.500000"};
  TumFixture fx;
  cv::RNG rng(7767517);
  std::ofstream rgb_txt(dir / "rgb.txt"), depth_txt(dir / "depth.txt");
  rgb_txt << "# color images\n# file: 'gpos_tum_fixture.bag'\n# timestamp filename\n";
  depth_txt << "# depth maps\n# file: 'gpos_tum_fixture.bag'\n# timestamp filename\n";
  for (size_t k = 0; k < rgb_t.size(); ++k) {
    cv::Mat color(480, 640, CV_8UC3, cv::Scalar(30 * k, 200 - 40 * k, 90));
    rng.fill(color.rowRange(0, 8), cv::RNG::UNIFORM, 0, 256);
    cv::imwrite((dir / "rgb" / (rgb_t[k] + ".png")).string(), color);
    rgb_txt << rgb_t[k] << " rgb/" << rgb_t[k] << ".png\n";
    fx.color.push_back(color);
    fx.t_us.push_back(static_cast<int64_t>(k == 3 ? 100000 : 33000 * k));
  }
  for (size_t k = 0; k < depth_t.size(); ++k) {
    cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(5000 + 1000 * k));
    rng.fill(depth.rowRange(1, 9), cv::RNG::UNIFORM, 0, 65536);
    depth.at<uint16_t>(0, 0) = 0;
    depth.at<uint16_t>(0, 1) = 5000;
    depth.at<uint16_t>(0, 2) = 3;
    depth.at<uint16_t>(0, 3) = 2;
    depth.at<uint16_t>(0, 4) = 65535;
    cv::imwrite((dir / "depth" / (depth_t[k] + ".png")).string(), depth);
    depth_txt << depth_t[k] << " depth/" << depth_t[k] << ".png\n";
    if (k < 4) fx.depth_raw.push_back(depth);
  }
  return fx;
}

}  // namespace gpos::io::testing
