// gpos/data/json_fields.h: typed, checked access to JSON fields for the dataset readers.
//
// Every reader in gpos/data turns untrusted files into samples; these helpers give each of them
// the same error messages, always prefixed with `where` (the file and the entry, e.g.
// "ann.json: annotation 70" or "DIR/labels.jsonl line 12"):
//   "<where>: missing key \"bbox\""
//   "<where>: \"bbox\" must be an array, got string"
//   "<where>: \"lefthand_kpts\" has 60 values, expected 63"
// All errors are kInvalidArgument. Nothing here throws: the accessors check types before every
// nlohmann::json conversion.
//
//   GPOS_ASSIGN_OR_RETURN(double area, NumberField(ann, "area", where));
//   const Json* united = OptionalField(rec, "united_bbox");   // nullptr when missing or null
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::data::internal {

// nlohmann's name of the JSON type: "null", "boolean", "number", "string", "array", "object".
std::string TypeName(const Json& j);

// The value at `key`; error when `obj` is not an object or the key is missing.
StatusOr<const Json*> Field(const Json& obj, std::string_view key, const std::string& where);
// The value at `key`, or nullptr when `obj` is not an object, the key is missing or it is null.
const Json* OptionalField(const Json& obj, std::string_view key);

// Scalars. `what` names the value in messages (usually the key).
StatusOr<double> AsNumber(const Json& j, const std::string& what, const std::string& where);
// A number with an integral value (1 and 1.0 both pass; 1.5 does not).
StatusOr<int64_t> AsInt(const Json& j, const std::string& what, const std::string& where);
StatusOr<bool> AsBool(const Json& j, const std::string& what, const std::string& where);
StatusOr<std::string> AsString(const Json& j, const std::string& what, const std::string& where);

StatusOr<double> NumberField(const Json& obj, std::string_view key, const std::string& where);
StatusOr<int64_t> IntField(const Json& obj, std::string_view key, const std::string& where);
StatusOr<bool> BoolField(const Json& obj, std::string_view key, const std::string& where);
StatusOr<std::string> StringField(const Json& obj, std::string_view key, const std::string& where);

// A flat array of numbers; expected_size < 0 accepts any length.
StatusOr<std::vector<double>> AsNumbers(const Json& j, const std::string& what,
                                        const std::string& where, int expected_size = -1);
StatusOr<std::vector<double>> NumbersField(const Json& obj, std::string_view key,
                                           const std::string& where, int expected_size = -1);
// rows x cols nested list of numbers ([[..],[..]]), row-major into a flat vector.
StatusOr<std::vector<double>> AsMatrix(const Json& j, int rows, int cols, const std::string& what,
                                       const std::string& where);

// Reads a JSON-lines file: calls `fn(line_number (1-based), where, value)` for every non-blank
// line, where `where` is "<path> line <n>". A line that is not JSON gives
// "<path> line <n>: not valid JSON (...)". Missing file: kNotFound. Stops at the first error.
Status ForEachJsonLine(const std::string& path,
                       const std::function<Status(int, const std::string&, const Json&)>& fn);

}  // namespace gpos::data::internal
