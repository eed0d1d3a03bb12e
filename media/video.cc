#include "rtwin/media/video.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/output.h"

extern char** environ;

namespace rtw::media {
namespace {

// Starts `argv` with its stdin on a new pipe (and stdout/stderr to
// /dev/null); returns the pid and the pipe's write end.
pid_t Spawn(const std::vector<std::string>& argv, int* stdin_fd) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[1]);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  // Registered: killed and reaped on a signal before the temporaries go.
  const int rc = SpawnChild(&pid, args[0], &actions, args.data());
  posix_spawn_file_actions_destroy(&actions);
  close(fds[0]);
  if (rc != 0) {
    close(fds[1]);
    throw std::runtime_error(fmt::format("cannot start {}: {} (install ffmpeg: "
                                         "scripts/install_deps.sh)",
                                         argv[0], std::strerror(rc)));
  }
  *stdin_fd = fds[1];
  return pid;
}

void WriteAll(int fd, const std::uint8_t* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("writing to ffmpeg failed: ") + std::strerror(errno));
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
}

int Wait(pid_t pid) {
  int status = 0;
  if (WaitChild(pid, &status) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Creates the temporary `path` of the output `target`; a target the user
// named that cannot be written is bad input (InputError, exit 2).
void CheckWritable(const std::string& path, const std::string& target) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) throw InputError(target, 0, 0, fmt::format("cannot write: {}", std::strerror(errno)));
  std::fclose(f);
}

std::vector<std::string> RawInput(int width, int height, double fps) {
  return {"ffmpeg", "-nostdin", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt",
          "rgb24", "-s", fmt::format("{}x{}", width, height), "-r", fmt::format("{:g}", fps),
          "-i", "pipe:0"};
}

}  // namespace

void CheckVideoTarget(const std::string& path) {
  CheckOutputFile(path);
  const std::string probe = fmt::format("{}.tmp-{}", path, static_cast<long>(getpid()));
  // Registered, so a signal while the probe exists removes it as well.
  const TemporaryPath guard(probe);  // removes the probe
  CheckWritable(probe, path);
}

bool HasExtension(const std::string& path, const std::string& suffix) {
  if (path.size() < suffix.size()) return false;
  for (std::size_t i = 0; i < suffix.size(); ++i) {
    if (std::tolower(path[path.size() - suffix.size() + i]) != std::tolower(suffix[i])) {
      return false;
    }
  }
  return true;
}

VideoWriter::VideoWriter(std::string path, int width, int height, const VideoOptions& o)
    : path_(std::move(path)), width_(width), height_(height) {
  if (width % 2 != 0 || height % 2 != 0) {
    throw std::invalid_argument(
        fmt::format("video size {} x {}: width and height must be even (H.264, yuv420p)",
                    width, height));
  }
  if (!(o.fps > 0 && o.fps <= 240)) {
    throw std::invalid_argument(fmt::format("frame rate {} out of range (0, 240]", o.fps));
  }
  tmp_path_ = fmt::format("{}.tmp-{}", path_, static_cast<long>(getpid()));
  tmp_ = std::make_unique<TemporaryPath>(tmp_path_);
  CheckWritable(tmp_path_, path_);
  // The +bitexact flags keep the output byte-identical across runs.
  std::vector<std::string> argv = RawInput(width, height, o.fps);
  for (const char* a : {"-an", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-threads", "1"}) {
    argv.push_back(a);
  }
  argv.insert(argv.end(), {"-preset", o.preset, "-crf", std::to_string(o.crf), "-fflags",
                           "+bitexact", "-flags:v", "+bitexact", "-movflags", "+faststart",
                           "-f", "mp4", tmp_path_});
  signal(SIGPIPE, SIG_IGN);  // a dying ffmpeg must not kill us
  try {
    pid_ = Spawn(argv, &fd_);
  } catch (...) {
    std::remove(tmp_path_.c_str());  // CheckWritable created it; no destructor runs
    throw;
  }
}

VideoWriter::~VideoWriter() {
  if (!finished_) Abort();
}

void VideoWriter::Abort() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    Wait(pid_);
  }
  pid_ = -1;
  std::remove(tmp_path_.c_str());
  finished_ = true;
}

void VideoWriter::AddFrame(const Image& frame) {
  if (frame.width != width_ || frame.height != height_) {
    throw std::invalid_argument(fmt::format("frame {} x {} does not match the video {} x {}",
                                            frame.width, frame.height, width_, height_));
  }
  WriteAll(fd_, frame.rgb.data(), frame.rgb.size());
  ++frames_;
}

void VideoWriter::Finish() {
  if (finished_) return;
  close(fd_);
  fd_ = -1;
  const int rc = Wait(pid_);
  pid_ = -1;
  finished_ = true;
  if (rc != 0 || frames_ == 0) {
    std::remove(tmp_path_.c_str());
    throw std::runtime_error(fmt::format("{}: ffmpeg failed (exit {}, {} frames)", path_, rc,
                                         frames_));
  }
  if (std::rename(tmp_path_.c_str(), path_.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp_path_.c_str());
    throw std::runtime_error(fmt::format("{}: cannot rename into place: {}", path_, why));
  }
  tmp_->Release();
}

void WritePng(const std::string& path, const Image& image) {
  const std::string tmp = fmt::format("{}.tmp-{}", path, static_cast<long>(getpid()));
  TemporaryPath guard(tmp);  // removed on a signal or an error
  CheckWritable(tmp, path);
  std::vector<std::string> argv = RawInput(image.width, image.height, 1);
  argv.insert(argv.end(), {"-frames:v", "1", "-fflags", "+bitexact", "-f", "image2", "-c:v",
                           "png", tmp});
  signal(SIGPIPE, SIG_IGN);
  int fd = -1;
  const pid_t pid = Spawn(argv, &fd);
  try {
    WriteAll(fd, image.rgb.data(), image.rgb.size());
  } catch (...) {
    close(fd);
    Wait(pid);
    std::remove(tmp.c_str());
    throw;
  }
  close(fd);
  const int rc = Wait(pid);
  if (rc != 0 || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("{}: writing the PNG failed (ffmpeg exit {})", path, rc));
  }
  guard.Release();
}

}  // namespace rtw::media
