// Small string helpers shared by the readers.
#ifndef RTW_SRC_BASE_TEXT_H_
#define RTW_SRC_BASE_TEXT_H_

#include <cstddef>
#include <string>
#include <string_view>

namespace rtw {

// `s` without leading and trailing white space (space, tab, CR, LF, VT, FF).
std::string Trim(std::string_view s);

// The file name of `path` without its folder and last extension
// ("a/b/trial.csv" -> "trial").
std::string Stem(const std::string& path);

// Input text for an error message: at most `max_chars` bytes (cut at a UTF-8
// character boundary, "..." and the full length appended when cut), with
// control bytes and invalid UTF-8 shown as \xHH, so that a 10 MB field or a
// binary file never floods the terminal.
std::string Clip(std::string_view text, std::size_t max_chars = 80);

// True when `text` is valid UTF-8.
bool IsValidUtf8(std::string_view text);

}  // namespace rtw

#endif  // RTW_SRC_BASE_TEXT_H_
