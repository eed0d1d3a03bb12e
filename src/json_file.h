// Reading JSON input files with errors that name the file, line and column.
#ifndef RTW_SRC_JSON_FILE_H_
#define RTW_SRC_JSON_FILE_H_

#include <string>

#include <nlohmann/json.hpp>

namespace rtw {

// Parses the JSON file at `path`. Throws std::invalid_argument: "<path>:
// cannot open <what> file", or "<path>:<line>:<column>: invalid JSON: ...".
nlohmann::json ReadJsonFile(const std::string& path, const std::string& what);

}  // namespace rtw

#endif  // RTW_SRC_JSON_FILE_H_
