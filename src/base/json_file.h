// Reading JSON input with errors that name the file, line, column and field.
//
// ParseJson rejects, before anything recurses over the document: nesting
// deeper than kMaxJsonDepth, duplicate keys in an object, and numbers that
// overflow a double, each at file:line:column. Every nlohmann exception
// becomes an InputError. The Json* field readers below are the one set the
// readers of geometry, placement, perturbation and report files share; their
// errors are "<source>: field '<a.b[2]>': <what>" with at most ~80
// characters of the offending value quoted.
#ifndef RTW_SRC_BASE_JSON_FILE_H_
#define RTW_SRC_BASE_JSON_FILE_H_

#include <cstdint>
#include <set>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace rtw {

// Deepest nesting of arrays and objects accepted in an input file. rtwin's
// formats need at most 5; the limit keeps recursive code (dump, compare,
// destroy) far from the stack's end.
inline constexpr int kMaxJsonDepth = 64;

// Parses `text` (a UTF-8 BOM at the start is skipped); `source` names it in
// errors. Throws InputError.
nlohmann::json ParseJson(std::string_view text, const std::string& source);

// Reads (ReadInputFile: size limits, no folders) and parses the JSON file at
// `path`; `what` names the kind of file ("placement"). Throws InputError.
nlohmann::json ReadJsonFile(const std::string& path, const std::string& what);

// Field readers. `field` is the full path of the value ("arms.left.X_SF.p").
[[noreturn]] void JsonFieldError(const std::string& source, const std::string& field,
                                 const std::string& what);
// `j` as JSON text for a message, at most ~80 characters.
std::string JsonPreview(const nlohmann::json& j);
// "path.key", or "key" at the top level.
std::string JsonFieldPath(const std::string& path, const std::string& key);
// obj[key]; error "missing" when absent.
const nlohmann::json& JsonMember(const nlohmann::json& obj, const std::string& key,
                                 const std::string& source, const std::string& path);
const nlohmann::json& JsonObject(const nlohmann::json& j, const std::string& source,
                                 const std::string& field);
// A finite number.
double JsonNumber(const nlohmann::json& j, const std::string& source, const std::string& field);
// An integer in [lo, hi] (given as a JSON integer, or a float with no fraction).
std::int64_t JsonInteger(const nlohmann::json& j, const std::string& source,
                         const std::string& field, std::int64_t lo, std::int64_t hi);
// An array of three finite numbers.
Eigen::Vector3d JsonVector3(const nlohmann::json& j, const std::string& source,
                            const std::string& field);
std::string JsonString(const nlohmann::json& j, const std::string& source,
                       const std::string& field);
bool JsonBool(const nlohmann::json& j, const std::string& source, const std::string& field);
// Rejects keys of `obj` not in `known`, and a "comment" that is not a string
// (when "comment" is known).
void JsonRejectUnknown(const nlohmann::json& obj, const std::set<std::string>& known,
                       const std::string& source, const std::string& path);

// Checks a result before it is written: every number in `j` is finite (JSON
// has no NaN or infinity; nlohmann::json would write null). Throws
// std::runtime_error "<what>: '<path>' is not finite (nan)", the path as in
// the readers ("paradigms.zoh.snr_db", "points[3].kp").
void RequireFiniteJson(const nlohmann::json& j, const std::string& what);

}  // namespace rtw

#endif  // RTW_SRC_BASE_JSON_FILE_H_
