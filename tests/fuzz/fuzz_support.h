// Shared by the libFuzzer targets (tests/fuzz/README.md): the input as a
// file (the readers take paths, as the commands do) and the exceptions that
// count as a clean rejection. Anything else escaping a reader (a library
// exception, std::out_of_range, bad_alloc) or any sanitizer report is a bug.
#ifndef RTW_TESTS_FUZZ_FUZZ_SUPPORT_H_
#define RTW_TESTS_FUZZ_FUZZ_SUPPORT_H_

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "rtwin/src/base/errors.h"

namespace rtw::fuzz {

// A folder private to this fuzzing process.
inline const std::string& WorkDir() {
  static const std::string dir = [] {
    const std::string d = std::filesystem::temp_directory_path().string() + "/rtw_fuzz_" +
                          std::to_string(static_cast<long>(getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// Writes the fuzz input to WorkDir()/name; returns the path.
inline std::string InputFile(const std::uint8_t* data, std::size_t size, const std::string& name) {
  const std::string path = WorkDir() + "/" + name;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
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
