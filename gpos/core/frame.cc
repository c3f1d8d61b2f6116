// gpos/core/frame.cc: frame validation.
#include "gpos/core/frame.h"

#include <sstream>

namespace gpos {

std::string MatTypeName(int type) {
  static const char* kDepth[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
  int depth = CV_MAT_DEPTH(type);
  int cn = CV_MAT_CN(type);
  std::ostringstream os;
  os << "CV_" << kDepth[depth & 7] << "C" << cn;
  return os.str();
}

Status ValidateFrame(const Frame& f, const std::string& what) {
  std::ostringstream os;
  if (f.color.empty()) return InvalidArgumentError(what + ": colour image is empty");
  if (f.color.type() != CV_8UC3) {
    os << what << ": colour image must be CV_8UC3, got " << MatTypeName(f.color.type());
    return InvalidArgumentError(os.str());
  }
  if (f.has_depth()) {
    if (f.depth.type() != CV_16UC1) {
      os << what << ": depth image must be CV_16UC1 (millimetres), got " << MatTypeName(f.depth.type());
      return InvalidArgumentError(os.str());
    }
    if (f.depth.size() != f.color.size()) {
      os << what << ": depth is " << f.depth.cols << "x" << f.depth.rows << " but colour is "
         << f.color.cols << "x" << f.color.rows;
      return InvalidArgumentError(os.str());
    }
  }
  return OkStatus();
}

}  // namespace gpos
