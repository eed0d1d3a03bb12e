#include "rtwin/src/base/output.h"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <mutex>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/provenance.h"

extern char** environ;

namespace rtw {
namespace {

namespace fs = std::filesystem;

// Temporary paths to remove on a signal. The handler may only make
// async-signal-safe calls: fixed storage, lock-free atomics, unlink, rmdir.
constexpr int kSlots = 128;
constexpr std::size_t kPathMax = 4096;
enum SlotState : int { kFree = 0, kFile = 1, kFolder = 2, kBusy = 3 };
struct Slot {
  std::atomic<int> state{kFree};
  char path[kPathMax];
};
Slot g_slots[kSlots];
std::atomic<int> g_order{0};  // registration counter, for reverse removal
int g_slot_order[kSlots];

// Child processes (ffmpeg, the plot script) writing into a temporary: killed
// and reaped before the temporaries go, so none writes on after.
constexpr int kChildSlots = 32;
std::atomic<pid_t> g_children[kChildSlots];
// Spawns between posix_spawnp and the child's registration. The spawning
// thread holds the signals off, but a signal sent to the process goes to
// another thread (a frame worker, llvmpipe's), whose handler must wait for
// the child to be registered, or the child outlives us and writes its
// output after the temporaries are gone.
std::atomic<int> g_spawning{0};

// Removes the folder `name` in `parent_fd` with everything in it, without
// allocating (getdents64 into a stack buffer); `depth` bounds the recursion.
void RemoveTreeAt(int parent_fd, const char* name, int depth) {
  const int fd = openat(parent_fd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd >= 0) {
    alignas(8) char buf[4096];
    for (;;) {
      const long n = syscall(SYS_getdents64, fd, buf, sizeof buf);
      if (n <= 0) break;
      for (long off = 0; off < n;) {
        struct Dirent64 {
          unsigned long long d_ino;
          long long d_off;
          unsigned short d_reclen;
          unsigned char d_type;
          char d_name[1];
        };
        const auto* e = reinterpret_cast<const Dirent64*>(buf + off);
        off += e->d_reclen;
        const char* n0 = e->d_name;
        if (n0[0] == '.' && (n0[1] == 0 || (n0[1] == '.' && n0[2] == 0))) continue;
        if (unlinkat(fd, n0, 0) != 0 && depth > 0) RemoveTreeAt(fd, n0, depth - 1);
      }
    }
    close(fd);
  }
  unlinkat(parent_fd, name, AT_REMOVEDIR);
}

void RemoveRegistered() {
  // At most about 2 s: a spawn registers its child as soon as posix_spawnp
  // returns.
  for (int k = 0; k < 2000 && g_spawning.load(std::memory_order_acquire) > 0; ++k) {
    struct timespec ms = {0, 1000000};
    nanosleep(&ms, nullptr);
  }
  for (std::atomic<pid_t>& c : g_children) {
    const pid_t pid = c.load(std::memory_order_acquire);
    if (pid > 0) {
      kill(pid, SIGKILL);
      while (waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {
      }
    }
  }
  // Newest first: files before the folder that holds them; a folder goes
  // with whatever else is in it (a plot, a video another program wrote).
  for (int pass = 0; pass < 2; ++pass) {
    for (int k = kSlots - 1; k >= 0; --k) {
      const int s = g_slots[k].state.load(std::memory_order_acquire);
      if (s == kFile && pass == 0) unlink(g_slots[k].path);
      if (s == kFolder && pass == 1) RemoveTreeAt(AT_FDCWD, g_slots[k].path, 8);
    }
  }
}

extern "C" void OnSignal(int sig) {
  RemoveRegistered();
  signal(sig, SIG_DFL);
  raise(sig);
}

void InstallHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old {};
      if (sigaction(sig, nullptr, &old) != 0) continue;
      if (old.sa_handler != SIG_DFL) continue;  // ignored or someone else's
      struct sigaction sa {};
      sa.sa_handler = OnSignal;
      sigemptyset(&sa.sa_mask);
      sa.sa_flags = 0;
      sigaction(sig, &sa, nullptr);
    }
  });
}

// Registers `path`; returns the slot or -1 when full (then only the
// destructor cleans up).
int Register(const std::string& path, SlotState kind) {
  InstallHandlers();
  if (path.size() + 1 > kPathMax) return -1;
  for (int k = 0; k < kSlots; ++k) {
    int expected = kFree;
    if (g_slots[k].state.compare_exchange_strong(expected, kBusy)) {
      std::memcpy(g_slots[k].path, path.c_str(), path.size() + 1);
      g_slot_order[k] = g_order++;
      g_slots[k].state.store(kind, std::memory_order_release);
      return k;
    }
  }
  return -1;
}

void Unregister(int slot) {
  if (slot >= 0) g_slots[slot].state.store(kFree, std::memory_order_release);
}

// Blocks SIGINT, SIGTERM and SIGHUP in this thread for its lifetime.
class SignalHold {
 public:
  SignalHold() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &set, &old_);
  }
  ~SignalHold() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }

 private:
  sigset_t old_;
};

const char* KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

std::string TempName(const std::string& path) {
  return fmt::format("{}.tmp-{}", path, static_cast<long>(getpid()));
}

}  // namespace

namespace internal {
int RegisteredTemporaries() {
  int n = 0;
  for (const Slot& s : g_slots) n += s.state.load() == kFile || s.state.load() == kFolder;
  return n;
}
}  // namespace internal

TemporaryPath::TemporaryPath(std::string path) : path_(std::move(path)), slot_(Register(path_, kFile)) {}

TemporaryPath::~TemporaryPath() {
  if (slot_ == -2) return;
  std::remove(path_.c_str());
  Unregister(slot_);
}

void TemporaryPath::Release() {
  Unregister(slot_);
  slot_ = -2;
}

int SpawnChild(pid_t* pid, const char* file, const posix_spawn_file_actions_t* actions,
               char* const argv[]) {
  InstallHandlers();
  // Held off until the child is registered; the child starts with the mask
  // we had.
  sigset_t set, old;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, &old);
  g_spawning.fetch_add(1, std::memory_order_acq_rel);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setsigmask(&attr, &old);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK);
  const int rc = posix_spawnp(pid, file, actions, &attr, argv, environ);
  posix_spawnattr_destroy(&attr);
  if (rc == 0) {
    for (std::atomic<pid_t>& c : g_children) {
      pid_t expected = 0;
      if (c.compare_exchange_strong(expected, *pid)) break;
    }
  }
  g_spawning.fetch_sub(1, std::memory_order_acq_rel);
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  return rc;
}

int WaitChild(pid_t pid, int* status) {
  // Wait without reaping, then forget the child and reap it with signals
  // held, so the handler never kills a pid that is no longer ours.
  siginfo_t info {};
  while (waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOWAIT) < 0) {
    if (errno != EINTR) break;
  }
  const SignalHold hold;
  for (std::atomic<pid_t>& c : g_children) {
    pid_t expected = pid;
    c.compare_exchange_strong(expected, 0);
  }
  int st = 0;
  pid_t r;
  while ((r = waitpid(pid, &st, 0)) < 0 && errno == EINTR) {
  }
  if (status != nullptr) *status = st;
  return r;
}

void CheckOutputFile(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) return;  // absent (or unreachable: open says why)
  if (!S_ISREG(st.st_mode)) {
    throw InputError(path, 0, 0,
                     fmt::format("output is {}; rtwin writes only regular files and never "
                                 "replaces anything else",
                                 KindOf(st.st_mode)));
  }
}

AtomicFile::AtomicFile(std::string path, const Provenance* provenance)
    : path_(std::move(path)), tmp_path_(TempName(path_)) {
  CheckOutputFile(path_);
  if (provenance != nullptr && fs::path(path_).extension() == ".json") provenance_ = ProvenanceJson(*provenance).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  slot_ = Register(tmp_path_, kFile);
  out_.open(tmp_path_, std::ios::binary | std::ios::trunc);
  if (!out_) {
    // A target the user named that cannot be created (its folder missing,
    // a file where a folder should be, no permission): bad input, exit 2.
    const std::string why = std::strerror(errno);
    Unregister(slot_);
    throw InputError(path_, 0, 0, fmt::format("cannot write: {}", why));
  }
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    out_.close();
    std::remove(tmp_path_.c_str());
    Unregister(slot_);
  }
}

void AtomicFile::Commit() {
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  committed_ = true;
  if (!ok || out_.fail()) {
    std::remove(tmp_path_.c_str());
    Unregister(slot_);
    throw std::runtime_error(path_ + ": write failed");
  }
  if (!provenance_.empty()) {
    try {
      InjectProvenance(tmp_path_, nlohmann::json::parse(provenance_));
    } catch (...) {
      std::remove(tmp_path_.c_str());
      Unregister(slot_);
      throw;
    }
  }
  const SignalHold hold;
  if (std::rename(tmp_path_.c_str(), path_.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp_path_.c_str());
    Unregister(slot_);
    throw std::runtime_error(fmt::format("{}: cannot rename into place: {}", path_, why));
  }
  Unregister(slot_);
}

void AtomicFile::CommitWithPreamble(const std::string& preamble) {
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok || out_.fail()) {
    committed_ = true;
    std::remove(tmp_path_.c_str());
    Unregister(slot_);
    throw std::runtime_error(path_ + ": write failed");
  }
  // The first temporary becomes the body of a second one; the destructor of
  // `final` removes it if anything below throws, ours the first.
  const std::string body = tmp_path_;
  tmp_path_ += ".p";
  const int body_slot = slot_;
  slot_ = Register(tmp_path_, kFile);
  out_.open(tmp_path_, std::ios::binary | std::ios::trunc);
  bool copied = static_cast<bool>(out_);
  if (copied) {
    out_ << preamble;
    std::ifstream in(body, std::ios::binary);
    copied = static_cast<bool>(in);
    if (copied && in.peek() != std::ifstream::traits_type::eof()) out_ << in.rdbuf();
  }
  std::remove(body.c_str());
  Unregister(body_slot);
  if (!copied) {
    const std::string why = std::strerror(errno);
    out_.close();
    committed_ = true;
    std::remove(tmp_path_.c_str());
    Unregister(slot_);
    throw std::runtime_error(fmt::format("{}: cannot write: {}", path_, why));
  }
  Commit();
}

OutputFolder::OutputFolder(std::string path, std::string command, const Provenance* provenance)
    : path_(std::move(path)), command_(std::move(command)) {
  if (provenance != nullptr) provenance_ = ProvenanceJson(*provenance).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  while (path_.size() > 1 && path_.back() == '/') path_.pop_back();
  if (path_.empty()) throw InputError("(output)", 0, 0, "empty output folder name");
  tmp_path_ = TempName(path_);
  struct stat st {};
  if (stat(path_.c_str(), &st) == 0) {
    if (!S_ISDIR(st.st_mode)) {
      throw InputError(path_, 0, 0,
                       fmt::format("output folder is {}; give a folder (new or from an "
                                   "earlier rtwin run)",
                                   KindOf(st.st_mode)));
    }
    std::error_code ec;
    const bool empty = fs::is_empty(path_, ec) && !ec;
    // rtwin's marker only, a regular file (not a link): a report.json alone
    // (a user's, or a device named so) does not make a folder rtwin's.
    struct stat mst {};
    const std::string marker = (fs::path(path_) / kOutputMarker).string();
    const bool ours = lstat(marker.c_str(), &mst) == 0 && S_ISREG(mst.st_mode);
    if (!empty && !ours) {
      throw InputError(path_, 0, 0,
                       fmt::format("output folder exists and holds files that are not an rtwin "
                                   "output set (no {} marker); rtwin replaces a whole output "
                                   "folder, so give a new or empty one",
                                   kOutputMarker));
    }
  }
  const fs::path parent = fs::path(path_).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  fs::remove_all(tmp_path_, ec);  // a leftover of a killed run with our pid
  slots_.push_back(Register(tmp_path_, kFolder));
  if (mkdir(tmp_path_.c_str(), 0777) != 0) {
    const std::string why = std::strerror(errno);
    Unregister(slots_.back());
    throw InputError(path_, 0, 0, fmt::format("cannot create the output folder: {}", why));
  }
}

OutputFolder::~OutputFolder() { Abort(); }

void OutputFolder::Abort() {
  if (committed_) return;
  committed_ = true;
  std::error_code ec;
  fs::remove_all(tmp_path_, ec);
  for (int s : slots_) Unregister(s);
}

std::string OutputFolder::File(const std::string& name) {
  const std::string p = (fs::path(tmp_path_) / name).string();
  // Asked again for a file of the set (a plot drawn from its JSON, say): the
  // same path, registered and listed in the marker once.
  if (std::find(files_.begin(), files_.end(), name) != files_.end()) return p;
  files_.push_back(name);
  slots_.push_back(Register(p, kFile));
  return p;
}

void OutputFolder::Commit() {
  if (committed_) throw std::logic_error(path_ + ": output folder committed or aborted already");
  if (!provenance_.empty()) {
    const nlohmann::json block = nlohmann::json::parse(provenance_);
    std::error_code ec;
    std::vector<std::string> reports;
    for (const auto& e : fs::directory_iterator(tmp_path_, ec)) {
      const std::string n = e.path().filename().string();
      if (n[0] != '.' && e.path().extension() == ".json" && e.is_regular_file(ec)) reports.push_back(e.path().string());
    }
    for (const std::string& r : reports) InjectProvenance(r, block);
  }
  {
    std::ofstream marker(File(kOutputMarker), std::ios::binary | std::ios::trunc);
    marker << "rtwin output set written by: " << command_ << "\nfiles:";
    std::error_code ec;
    for (const std::string& f : files_) {
      // Only what is there: a file another program failed to write is not.
      if (f != kOutputMarker && fs::exists(fs::path(tmp_path_) / f, ec)) marker << ' ' << f;
    }
    // Then what other programs put there (a plot script's PNGs), sorted.
    std::vector<std::string> others;
    for (const auto& e : fs::directory_iterator(tmp_path_, ec)) {
      const std::string n = e.path().filename().string();
      if (n != kOutputMarker && std::find(files_.begin(), files_.end(), n) == files_.end()) {
        others.push_back(n);
      }
    }
    std::sort(others.begin(), others.end());
    for (const std::string& f : others) marker << ' ' << f;
    marker << '\n';
    if (!marker) throw std::runtime_error(path_ + ": cannot write the output marker");
  }
  const SignalHold hold;
  committed_ = true;
  struct stat st {};
  std::error_code ec;
  if (stat(path_.c_str(), &st) != 0) {
    if (std::rename(tmp_path_.c_str(), path_.c_str()) != 0) {
      const std::string why = std::strerror(errno);
      fs::remove_all(tmp_path_, ec);
      for (int s : slots_) Unregister(s);
      throw std::runtime_error(fmt::format("{}: cannot rename into place: {}", path_, why));
    }
  } else if (renameat2(AT_FDCWD, tmp_path_.c_str(), AT_FDCWD, path_.c_str(),
                       RENAME_EXCHANGE) == 0) {
    fs::remove_all(tmp_path_, ec);  // now the previous set
  } else {
    // No RENAME_EXCHANGE on this file system: move the old set aside first.
    const std::string old = path_ + fmt::format(".old-{}", static_cast<long>(getpid()));
    fs::remove_all(old, ec);
    if (std::rename(path_.c_str(), old.c_str()) != 0 ||
        std::rename(tmp_path_.c_str(), path_.c_str()) != 0) {
      const std::string why = std::strerror(errno);
      fs::remove_all(tmp_path_, ec);
      for (int s : slots_) Unregister(s);
      throw std::runtime_error(fmt::format("{}: cannot rename into place: {}", path_, why));
    }
    fs::remove_all(old, ec);
  }
  for (int s : slots_) Unregister(s);
}

}  // namespace rtw
