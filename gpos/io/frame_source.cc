// gpos/io/frame_source.cc: the frame-source scheme registry and RecordingSource.
#include "gpos/io/frame_source.h"

#include <cctype>
#include <filesystem>
#include <map>
#include <mutex>

#include "gpos/io/tum.h"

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
