// Reading a whole input file with limits, for every reader of user input.
#ifndef RTW_SRC_BASE_INPUT_FILE_H_
#define RTW_SRC_BASE_INPUT_FILE_H_

#include <cstddef>
#include <string>

namespace rtw {

// Largest input file rtwin reads (bytes). Trials, recordings and reports are
// far smaller; a device such as /dev/zero or an endless pipe stops here
// instead of eating all memory.
inline constexpr std::size_t kMaxInputBytes = std::size_t{512} << 20;

// The bytes of the file at `path` (`what` names it in errors: "trial",
// "placement", ...). Throws InputError for a missing or unreadable file, a
// directory, or more than `max_bytes` (regular files are checked by size
// before reading; pipes and devices while reading). A UTF-8 byte-order mark
// at the start is removed.
std::string ReadInputFile(const std::string& path, const std::string& what,
                          std::size_t max_bytes = kMaxInputBytes);

}  // namespace rtw

#endif  // RTW_SRC_BASE_INPUT_FILE_H_
