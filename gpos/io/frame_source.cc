// gpos/io/frame_source.cc: the frame-source scheme registry, spec options and RecordingSource.
#include "gpos/io/frame_source.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>

#include "gpos/io/openni2_source.h"
#include "gpos/io/tum.h"
#include "gpos/io/video_source.h"

namespace gpos::io {
namespace {

struct Registry {
  std::mutex mu;
  std::map<std::string, FrameSourceFactory> factories;
};

// The one global of io: a function-local static, built in schemes registered on first use.
Registry& GetRegistry() {
  static Registry* registry = [] {
    auto* r = new Registry();  // never destroyed: sources may be opened during static teardown
    r->factories["recording"] = [](const std::string& rest) -> StatusOr<std::unique_ptr<FrameSource>> {
      GPOS_ASSIGN_OR_RETURN(auto src, RecordingSource::Open(rest));
      return std::unique_ptr<FrameSource>(std::move(src));
    };
    r->factories["tum"] = [](const std::string& rest) -> StatusOr<std::unique_ptr<FrameSource>> {
      GPOS_ASSIGN_OR_RETURN(auto src, TumSource::Open(rest, TumOptions()));
      return std::unique_ptr<FrameSource>(std::move(src));
    };
    r->factories["openni2"] = [](const std::string& rest) -> StatusOr<std::unique_ptr<FrameSource>> {
      GPOS_ASSIGN_OR_RETURN(auto src, OpenNi2Source::Open(rest, OpenNi2Options()));
      return std::unique_ptr<FrameSource>(std::move(src));
    };
    r->factories["v4l2"] = [](const std::string& rest) -> StatusOr<std::unique_ptr<FrameSource>> {
      GPOS_ASSIGN_OR_RETURN(auto src, VideoSource::OpenV4l2Spec(rest));
      return std::unique_ptr<FrameSource>(std::move(src));
    };
    r->factories["video"] = [](const std::string& rest) -> StatusOr<std::unique_ptr<FrameSource>> {
      GPOS_ASSIGN_OR_RETURN(auto src, VideoSource::OpenVideoSpec(rest));
      return std::unique_ptr<FrameSource>(std::move(src));
    };
    return r;
  }();
  return *registry;
}

std::string SchemeList() {
  std::string out;
  for (const std::string& s : FrameSourceSchemes()) out += (out.empty() ? "" : ", ") + s + ":";
  return out;
}

// A URI-like scheme: a letter, then letters, digits, '_', '+', '-', '.'.
bool LooksLikeScheme(const std::string& s) {
  if (s.empty() || !std::isalpha(static_cast<unsigned char>(s[0]))) return false;
  for (char c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '+' && c != '-' && c != '.') return false;
  }
  return true;
}

}  // namespace

FrameSource::~FrameSource() = default;

void RegisterFrameSourceScheme(const std::string& scheme, FrameSourceFactory factory) {
  Registry& r = GetRegistry();
  std::lock_guard<std::mutex> lock(r.mu);
  r.factories[scheme] = std::move(factory);
}

std::vector<std::string> FrameSourceSchemes() {
  Registry& r = GetRegistry();
  std::lock_guard<std::mutex> lock(r.mu);
  std::vector<std::string> names;
  for (const auto& [name, f] : r.factories) names.push_back(name);
  return names;
}

StatusOr<std::unique_ptr<FrameSource>> OpenFrameSource(const std::string& spec) {
  if (spec.empty()) return InvalidArgumentError("empty frame source; use one of " + SchemeList());
  std::error_code ec;
  const size_t colon = spec.find(':');
  const std::string scheme = colon == std::string::npos ? "" : spec.substr(0, colon);
  if (LooksLikeScheme(scheme)) {
    FrameSourceFactory factory;
    {
      Registry& r = GetRegistry();
      std::lock_guard<std::mutex> lock(r.mu);
      auto it = r.factories.find(scheme);
      if (it != r.factories.end()) factory = it->second;
    }
    if (factory) {
      auto src = factory(spec.substr(colon + 1));
      if (!src.ok()) return src.status().WithContext("cannot open frame source '" + spec + "'");
      return src;
    }
    // "odd:name" may still be a folder; otherwise it is an unknown scheme.
    if (!std::filesystem::exists(std::filesystem::path(spec) / "recording.json", ec)) {
      return InvalidArgumentError("unknown frame source scheme '" + scheme + ":' in '" + spec + "'; known schemes: " +
                                  SchemeList());
    }
  }
  if (std::filesystem::exists(std::filesystem::path(spec) / "recording.json", ec)) return OpenFrameSource("recording:" + spec);
  return InvalidArgumentError("'" + spec + "' is neither 'scheme:...' nor a gpos recording folder (no recording.json); "
                              "known schemes: " + SchemeList());
}

StatusOr<double> SourceQuery::Number(const std::string& key, double fallback) const {
  auto it = options.find(key);
  if (it == options.end()) return fallback;
  const std::string& v = it->second;
  char* end = nullptr;
  const double x = v.empty() ? 0.0 : std::strtod(v.c_str(), &end);
  if (v.empty() || *end != 0 || !std::isfinite(x) || std::isspace(static_cast<unsigned char>(v[0]))) {
    return InvalidArgumentError("option " + key + "=" + v + " is not a number");
  }
  return x;
}

StatusOr<SourceQuery> ParseSourceQuery(const std::string& rest, const std::vector<std::string>& allowed) {
  SourceQuery q;
  const size_t mark = rest.find('?');
  q.target = rest.substr(0, mark);
  if (mark == std::string::npos) return q;
  std::string allowed_list;
  for (const std::string& a : allowed) allowed_list += (allowed_list.empty() ? "" : ", ") + a;
  if (allowed.empty()) allowed_list = "none";
  const std::string query = rest.substr(mark + 1);
  size_t begin = 0;
  while (begin <= query.size()) {
    const size_t amp = std::min(query.find('&', begin), query.size());
    const std::string pair = query.substr(begin, amp - begin);
    const size_t eq = pair.find('=');
    const std::string key = pair.substr(0, eq);
    if (eq == std::string::npos || key.empty()) {
      return InvalidArgumentError("'" + rest + "': expected options as ?key=value&key=value, got '" + pair +
                                  "' (options: " + allowed_list + ")");
    }
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      return InvalidArgumentError("'" + rest + "': unknown option '" + key + "' (options: " + allowed_list + ")");
    }
    if (!q.options.emplace(key, pair.substr(eq + 1)).second) {
      return InvalidArgumentError("'" + rest + "': option '" + key + "' given twice");
    }
    begin = amp + 1;
  }
  return q;
}

StatusOr<std::unique_ptr<RecordingSource>> RecordingSource::Open(const std::string& dir) {
  GPOS_ASSIGN_OR_RETURN(auto reader, RecordingReader::Open(dir));
  return std::unique_ptr<RecordingSource>(new RecordingSource(std::move(reader)));
}

StatusOr<std::optional<Frame>> RecordingSource::Next() {
  last_truth_.reset();
  if (next_ >= reader_->size()) return std::optional<Frame>();
  GPOS_ASSIGN_OR_RETURN(Frame f, reader_->Read(next_));
  if (reader_->info().has_truth) {
    GPOS_ASSIGN_OR_RETURN(Json t, reader_->ReadTruth(next_));
    last_truth_ = std::move(t);
  }
  ++next_;
  return std::optional<Frame>(std::move(f));
}

std::string RecordingSource::description() const {
  return "recording:" + reader_->dir() + " (" + std::to_string(reader_->size()) + " frames)";
}

}  // namespace gpos::io
