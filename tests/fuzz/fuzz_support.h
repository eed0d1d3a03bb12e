// Shared by the libFuzzer targets (tests/fuzz/README.md): the input as a
// file (the readers take paths, as the commands do) and the exceptions that
// count as a clean rejection. Anything else escaping a reader (a library
// exception, std::out_of_range, bad_alloc) or any sanitizer report is a bug.
#ifndef RTW_TESTS_FUZZ_FUZZ_SUPPORT_H_
#define RTW_TESTS_FUZZ_FUZZ_SUPPORT_H_

#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "rtwin/src/base/errors.h"

namespace rtw::fuzz {

// A folder private to this fuzzing process, removed when it exits normally.
// In /dev/shm where there is one: the input is rewritten for every
// execution, and on ext4 (/tmp here) truncating and rewriting a file makes
// the close flush it to disk, a fifth of an execution of the JSON targets.
inline const std::string& WorkDir() {
  static const std::string dir = [] {
    std::error_code ec;
    const std::filesystem::path shm("/dev/shm");
    const std::filesystem::path base =
        std::filesystem::is_directory(shm, ec) && access("/dev/shm", W_OK) == 0
            ? shm
            : std::filesystem::temp_directory_path();
    const std::string d =
        (base / ("rtw_fuzz_" + std::to_string(static_cast<long>(getpid())))).string();
    std::filesystem::create_directories(d);
    return d;
  }();
  static const bool cleanup = [] {
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(WorkDir(), ec);
    });
    return true;
  }();
  (void)cleanup;
  return dir;
}

// Writes the fuzz input to `path` (truncated and rewritten: the targets
// reuse one path for every input).
inline void WriteFile(const std::string& path, const std::uint8_t* data, std::size_t size) {
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) std::abort();  // the fuzzer's own folder: not an input's fault
  for (std::size_t done = 0; done < size;) {
    const ssize_t n = write(fd, data + done, size - done);
    if (n <= 0) std::abort();
    done += static_cast<std::size_t>(n);
  }
  close(fd);
}

// Writes the fuzz input to WorkDir()/name, the same file for every input of
// the process; returns the path.
inline std::string InputFile(const std::uint8_t* data, std::size_t size, const std::string& name) {
  std::string path = WorkDir() + "/" + name;
  WriteFile(path, data, size);
  return path;
}

// Runs `f`; bad input must end in InputError or std::invalid_argument.
template <typename F>
void ExpectCleanRejection(F&& f) {
  try {
    f();
  } catch (const rtw::InputError&) {
  } catch (const std::invalid_argument&) {
  }
}

}  // namespace rtw::fuzz

#endif  // RTW_TESTS_FUZZ_FUZZ_SUPPORT_H_
