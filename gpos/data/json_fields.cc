// gpos/data/json_fields.cc: checked JSON field access shared by the dataset readers.
#include "gpos/data/json_fields.h"

#include <cmath>
#include <fstream>

namespace gpos::data::internal {
namespace {
std::string Quoted(std::string_view s) { return "\"" + std::string(s) + "\""; }
}  // namespace

std::string TypeName(const Json& j) { return j.type_name(); }

StatusOr<const Json*> Field(const Json& obj, std::string_view key, const std::string& where) {
  if (!obj.is_object())
    return InvalidArgumentError(where + ": expected a JSON object, got " + TypeName(obj));
  auto it = obj.find(key);
  if (it == obj.end()) return InvalidArgumentError(where + ": missing key " + Quoted(key));
  return &*it;
}

const Json* OptionalField(const Json& obj, std::string_view key) {
  if (!obj.is_object()) return nullptr;
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return nullptr;
  return &*it;
}

StatusOr<double> AsNumber(const Json& j, const std::string& what, const std::string& where) {
  if (!j.is_number())
    return InvalidArgumentError(where + ": " + Quoted(what) + " must be a number, got " + TypeName(j));
  double v = j.get<double>();
  if (!std::isfinite(v)) return InvalidArgumentError(where + ": " + Quoted(what) + " is not finite");
  return v;
}

StatusOr<int64_t> AsInt(const Json& j, const std::string& what, const std::string& where) {
  if (j.is_number_integer()) return j.get<int64_t>();
  if (j.is_number_float()) {
    double v = j.get<double>();
    if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 9e15) return static_cast<int64_t>(v);
    return InvalidArgumentError(where + ": " + Quoted(what) + " must be an integer, got " +
                                j.dump());
  }
  return InvalidArgumentError(where + ": " + Quoted(what) + " must be an integer, got " + TypeName(j));
}

StatusOr<bool> AsBool(const Json& j, const std::string& what, const std::string& where) {
  if (!j.is_boolean())
    return InvalidArgumentError(where + ": " + Quoted(what) + " must be a boolean, got " + TypeName(j));
  return j.get<bool>();
}

StatusOr<std::string> AsString(const Json& j, const std::string& what, const std::string& where) {
  if (!j.is_string())
    return InvalidArgumentError(where + ": " + Quoted(what) + " must be a string, got " + TypeName(j));
  return j.get<std::string>();
}

StatusOr<double> NumberField(const Json& obj, std::string_view key, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, Field(obj, key, where));
  return AsNumber(*v, std::string(key), where);
}

StatusOr<int64_t> IntField(const Json& obj, std::string_view key, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, Field(obj, key, where));
  return AsInt(*v, std::string(key), where);
}

StatusOr<bool> BoolField(const Json& obj, std::string_view key, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, Field(obj, key, where));
  return AsBool(*v, std::string(key), where);
}

StatusOr<std::string> StringField(const Json& obj, std::string_view key, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, Field(obj, key, where));
  return AsString(*v, std::string(key), where);
}

StatusOr<std::vector<double>> AsNumbers(const Json& j, const std::string& what,
                                        const std::string& where, int expected_size) {
  if (!j.is_array())
    return InvalidArgumentError(where + ": " + Quoted(what) + " must be an array, got " + TypeName(j));
  if (expected_size >= 0 && j.size() != static_cast<size_t>(expected_size))
    return InvalidArgumentError(where + ": " + Quoted(what) + " has " + std::to_string(j.size()) +
                                " values, expected " + std::to_string(expected_size));
  std::vector<double> out;
  out.reserve(j.size());
  for (size_t i = 0; i < j.size(); ++i) {
    const Json& v = j[i];
    if (!v.is_number())
      return InvalidArgumentError(where + ": " + Quoted(what) + "[" + std::to_string(i) +
                                  "] must be a number, got " + TypeName(v));
    double d = v.get<double>();
    if (!std::isfinite(d))
      return InvalidArgumentError(where + ": " + Quoted(what) + "[" + std::to_string(i) + "] is not finite");
    out.push_back(d);
  }
  return out;
}

StatusOr<std::vector<double>> NumbersField(const Json& obj, std::string_view key,
                                           const std::string& where, int expected_size) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, Field(obj, key, where));
  return AsNumbers(*v, std::string(key), where, expected_size);
}

StatusOr<std::vector<double>> AsMatrix(const Json& j, int rows, int cols, const std::string& what,
                                       const std::string& where) {
  if (!j.is_array())
    return InvalidArgumentError(where + ": " + Quoted(what) + " must be an array, got " + TypeName(j));
  if (j.size() != static_cast<size_t>(rows))
    return InvalidArgumentError(where + ": " + Quoted(what) + " has " + std::to_string(j.size()) +
                                " rows, expected " + std::to_string(rows) + "x" + std::to_string(cols));
  std::vector<double> out;
  out.reserve(static_cast<size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r) {
    std::string row_what = what + "[" + std::to_string(r) + "]";
    GPOS_ASSIGN_OR_RETURN(std::vector<double> row, AsNumbers(j[r], row_what, where, cols));
    out.insert(out.end(), row.begin(), row.end());
  }
  return out;
}

Status ForEachJsonLine(const std::string& path,
                       const std::function<Status(int, const std::string&, const Json&)>& fn) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open file");
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::string where = path + " line " + std::to_string(line_no);
    Json j;
    try {
      j = Json::parse(line);
    } catch (const std::exception& e) {
      return InvalidArgumentError(where + ": not valid JSON (" + e.what() + ")");
    }
    GPOS_RETURN_IF_ERROR(fn(line_no, where, j));
  }
  if (in.bad()) return DataLossError(path + ": read error after line " + std::to_string(line_no));
  return OkStatus();
}

}  // namespace gpos::data::internal
