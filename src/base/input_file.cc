#include "rtwin/src/base/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"

namespace rtw {
namespace {

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

// "placement " or "" for messages.
std::string Kind(const std::string& what) { return what.empty() ? what : what + " "; }

std::string MiB(std::size_t bytes) { return fmt::format("{:g} MiB", bytes / 1048576.0); }

}  // namespace

std::string ReadInputFile(const std::string& path, const std::string& what,
                          std::size_t max_bytes) {
  // O_NONBLOCK so that opening a FIFO with no writer does not hang; reads
  // are made blocking again below.
  const Fd fd(open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK));
  if (fd.get() < 0) {
    throw InputError(path, 0, 0,
                     fmt::format("cannot open {}file: {}", Kind(what), std::strerror(errno)));
  }
  struct stat st {};
  if (fstat(fd.get(), &st) != 0) {
    throw InputError(path, 0, 0, fmt::format("cannot stat {}file: {}", Kind(what), std::strerror(errno)));
  }
  if (S_ISDIR(st.st_mode)) {
    throw InputError(path, 0, 0, fmt::format("is a folder, expected a {}file", Kind(what)));
  }
  const int flags = fcntl(fd.get(), F_GETFL);
  if (flags >= 0) fcntl(fd.get(), F_SETFL, flags & ~O_NONBLOCK);
  const bool regular = S_ISREG(st.st_mode);
  if (regular && static_cast<std::size_t>(st.st_size) > max_bytes) {
    throw InputError(path, 0, 0,
                     fmt::format("{}file is {} bytes, more than the limit of {}", Kind(what),
                                 static_cast<long long>(st.st_size), MiB(max_bytes)));
  }
  std::string text;
  if (regular) text.reserve(static_cast<std::size_t>(st.st_size));
  char buffer[1 << 16];
  while (true) {
    const ssize_t n = read(fd.get(), buffer, sizeof buffer);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(path, 0, 0, fmt::format("read error: {}", std::strerror(errno)));
    }
    if (n == 0) break;
    if (text.size() + static_cast<std::size_t>(n) > max_bytes) {
      throw InputError(path, 0, 0,
                       fmt::format("{}input is longer than the limit of {} (a device or an "
                                   "endless stream?)",
                                   Kind(what), MiB(max_bytes)));
    }
    text.append(buffer, static_cast<std::size_t>(n));
  }
  if (text.size() >= 3 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.erase(0, 3);
  return text;
}

}  // namespace rtw
