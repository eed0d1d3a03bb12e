// Writing outputs so that no run leaves a half-written or mixed result
// (docs/formats.md, "Outputs").
//
// - AtomicFile: one file, written as `<path>.tmp-<pid>` and renamed over the
//   target on Commit().
// - OutputFolder: a set of files (replay's report.json and joints CSVs),
//   written into the temporary folder `<path>.tmp-<pid>` and swapped into
//   place with one rename on Commit(); the old set goes in the same step.
// Both refuse targets that are not regular files (folders, for
// OutputFolder): `--out /dev/null` or a FIFO is an error, never replaced.
// Temporary files and folders are removed when the object is destroyed
// uncommitted (an exception) and, through a SIGINT/SIGTERM/SIGHUP handler
// installed on first use, when the process is interrupted.
#ifndef RTW_SRC_BASE_OUTPUT_H_
#define RTW_SRC_BASE_OUTPUT_H_

#include <spawn.h>
#include <sys/types.h>

#include <fstream>
#include <string>
#include <vector>

namespace rtw {

struct Provenance;  // src/base/provenance.h

// Throws InputError unless `path` is absent or a regular file (symbolic
// links are followed).
void CheckOutputFile(const std::string& path);

// A `.json` target given a provenance gets it as OutputFolder's reports do
// (src/base/provenance.h), at Commit().
class AtomicFile {
 public:
  // `provenance` (nullptr: none; CSVs, files an OutputFolder stamps) is
  // copied here: it need not outlive the constructor.
  AtomicFile(std::string path, const Provenance* provenance);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return out_; }
  // Flushes, checks for write errors and renames; throws std::runtime_error.
  void Commit();
  // Commit() with `preamble` put before what was written: the mark of an
  // output a fault cut short (twin::IncompleteCsvLine). The text is copied
  // once into a second temporary file, which is renamed into place.
  void CommitWithPreamble(const std::string& preamble);

 private:
  std::string path_;
  std::string tmp_path_;
  std::string provenance_;  // for a `.json` target: as OutputFolder's
  std::ofstream out_;
  int slot_ = -1;
  bool committed_ = false;
};

// A path another program writes (ffmpeg's temporary video): removed on a
// signal, and by the destructor unless Release()d (it was renamed away).
class TemporaryPath {
 public:
  explicit TemporaryPath(std::string path);
  ~TemporaryPath();
  TemporaryPath(const TemporaryPath&) = delete;
  TemporaryPath& operator=(const TemporaryPath&) = delete;
  const std::string& path() const { return path_; }
  void Release();

 private:
  std::string path_;
  int slot_;
};

// posix_spawnp for a child that writes outputs (ffmpeg, the plot script):
// on SIGINT/SIGTERM/SIGHUP the handler kills it (SIGKILL) and reaps it
// before removing the temporaries, so nothing is written after. Returns
// posix_spawnp's code. WaitChild waits for it (retrying on EINTR), forgets
// it and returns waitpid's result, its status in `status`.
int SpawnChild(pid_t* pid, const char* file, const posix_spawn_file_actions_t* actions,
               char* const argv[]);
int WaitChild(pid_t pid, int* status);

// Name of the marker file in every committed output folder. A folder that
// exists is replaced only when it is empty or holds this marker (a regular
// file); anything else (a user's folder given as --out by mistake, a folder
// with only a report.json) is refused.
inline constexpr const char* kOutputMarker = ".rtwin-output";

class OutputFolder {
 public:
  // Checks the target and creates the temporary folder (and the target's
  // parent folders). `command` is written into the marker. `provenance`
  // (src/base/provenance.h; nullptr: none) is copied here, so it need not
  // outlive the constructor, and put into every top-level JSON object file
  // at Commit(), on whichever thread commits.
  OutputFolder(std::string path, std::string command, const Provenance* provenance);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::string& path() const { return path_; }
  // The temporary folder, for a program that draws several files into it
  // (the plot scripts); everything in it is committed and listed.
  const std::string& temporary_path() const { return tmp_path_; }
  // The path of `name` inside the temporary folder (registered for cleanup).
  std::string File(const std::string& name);
  // Puts the provenance (see the constructor) as "provenance" into each
  // `*.json` file directly in the folder (not hidden ones: plot data) that
  // holds a JSON object, writes the marker and swaps the folder into place (renameat2 with
  // RENAME_EXCHANGE where the file system has it, else two renames); the
  // previous set is deleted. SIGINT/SIGTERM are held off meanwhile.
  void Commit();
  // Removes the temporary folder now, as the destructor would (for owners
  // whose destruction comes late: a Python object); the target is untouched.
  void Abort();

 private:
  std::string path_;
  std::string tmp_path_;
  std::string command_;
  std::string provenance_;  // ProvenanceJson(...).dump(), or empty
  std::vector<std::string> files_;
  std::vector<int> slots_;
  bool committed_ = false;
};

namespace internal {
// Number of temporary paths registered for removal on a signal (tests).
int RegisteredTemporaries();
}  // namespace internal

}  // namespace rtw

#endif  // RTW_SRC_BASE_OUTPUT_H_
