// AtomicFile and OutputFolder (regressions: non-regular targets, a mixed
// output set, temporary files left by SIGINT/SIGTERM).
#include "rtwin/src/base/output.h"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "tests/test_support.h"

namespace rtw {
namespace {

namespace fs = std::filesystem;

std::string Fresh(const std::string& name) {
  const std::string dir =
      fmt::format("{}output_{}_{}", ::testing::TempDir(), static_cast<long>(getpid()), name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string Read(const std::string& path) {
  std::stringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

std::vector<std::string> Names(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// An output a fault cut short: what was written, after the preamble, in one
// rename; no temporary file stays.
TEST(OutputTest, CommitWithPreambleKeepsWhatWasWrittenMarked) {
  const std::string dir = Fresh("preamble");
  const std::string path = dir + "/out.csv";
  std::ofstream(path) << "old\n";
  {
    AtomicFile f(path, nullptr);
    f.stream() << "t,x\n0,1\n";
    EXPECT_EQ(Read(path), "old\n");
    f.CommitWithPreamble("# incomplete: stopped\n");
  }
  EXPECT_EQ(Read(path), "# incomplete: stopped\nt,x\n0,1\n");
  EXPECT_EQ(Names(dir), std::vector<std::string>{"out.csv"});
  EXPECT_EQ(internal::RegisteredTemporaries(), 0);
  {
    AtomicFile f(dir + "/empty.csv", nullptr);
    f.CommitWithPreamble("# only this\n");
  }
  EXPECT_EQ(Read(dir + "/empty.csv"), "# only this\n");
}

TEST(OutputTest, NonRegularTargetsAreRefusedNotReplaced) {
  // --out /dev/null used to become a regular file (as root, the real one).
  RTW_EXPECT_THROWS_MESSAGE(AtomicFile("/dev/null", nullptr), InputError,
                            "^/dev/null: output is a character device; rtwin writes only regular "
                            "files");
  const std::string dir = Fresh("fifo");
  const std::string fifo = dir + "/out.csv";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  RTW_EXPECT_THROWS_MESSAGE(AtomicFile(fifo, nullptr), InputError, "output is a FIFO");
  struct stat st {};
  ASSERT_EQ(stat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_EQ(Names(dir), std::vector<std::string>{"out.csv"});  // no temp file left
  RTW_EXPECT_THROWS_MESSAGE(AtomicFile(dir, nullptr), InputError, "output is a folder");
  RTW_EXPECT_THROWS_MESSAGE(OutputFolder(fifo, "test", nullptr), InputError, "output folder is a FIFO");
}

// A target that cannot be created (under a file, in a missing folder) is
// the user's input: InputError naming it (exit 2), not a runtime_error
// (exit 1); nothing is left behind (the adversarial sweep's "--out under a
// file" and "missing parent" cases).
TEST(OutputTest, UncreatableTargetsAreInputErrors) {
  const std::string dir = Fresh("uncreatable");
  std::ofstream(dir + "/afile") << "a user's file\n";
  for (const std::string& path : {dir + "/afile/sub.csv", dir + "/no/such/x.csv"}) {
    try {
      AtomicFile f(path, nullptr);
      ADD_FAILURE() << path << ": accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_NE(std::string(e.what()).find("cannot write"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(OutputFolder(dir + "/afile/sub", "test", nullptr), InputError);
  EXPECT_EQ(Names(dir), std::vector<std::string>{"afile"});
  EXPECT_EQ(Read(dir + "/afile"), "a user's file\n");
  EXPECT_EQ(internal::RegisteredTemporaries(), 0);
}

TEST(OutputTest, FolderIsSwappedWholeSoNoStaleFileStays) {
  const std::string root = Fresh("swap");
  const std::string out = root + "/result";
  {
    OutputFolder f(out, "test", nullptr);
    std::ofstream(f.File("report.json")) << "old";
    std::ofstream(f.File("joints_left.csv")) << "old left";
    f.Commit();
  }
  EXPECT_EQ(Names(out), (std::vector<std::string>{".rtwin-output", "joints_left.csv",
                                                  "report.json"}));
  {
    OutputFolder f(out, "test", nullptr);
    std::ofstream(f.File("report.json")) << "new";
    // Before the commit the old set is untouched.
    EXPECT_EQ(Read(out + "/report.json"), "old");
    f.Commit();
  }
  // The old joints_left.csv must not stay beside the new report.json.
  EXPECT_EQ(Names(out), (std::vector<std::string>{".rtwin-output", "report.json"}));
  EXPECT_EQ(Read(out + "/report.json"), "new");
  EXPECT_EQ(Names(root), std::vector<std::string>{"result"});  // no temp or old folder
  {
    OutputFolder f(out, "test", nullptr);
    std::ofstream(f.File("report.json")) << "aborted";
  }  // destroyed uncommitted, as by an exception
  EXPECT_EQ(Read(out + "/report.json"), "new");
  EXPECT_EQ(Names(root), std::vector<std::string>{"result"});
  EXPECT_EQ(internal::RegisteredTemporaries(), 0);
}

// A file asked for twice (written, then read by a plotter that writes
// another) is one file of the set: one path, listed once in the marker.
TEST(OutputTest, FileAskedForTwiceIsListedOnce) {
  const std::string out = Fresh("twice") + "/result";
  {
    OutputFolder f(out, "test", nullptr);
    const std::string a = f.File("curves.json");
    std::ofstream(a) << "{}";
    EXPECT_EQ(f.File("curves.json"), a);
    std::ofstream(f.File("report.json")) << "{}";
    f.Commit();
  }
  EXPECT_EQ(Read(out + "/.rtwin-output"),
            "rtwin output set written by: test\nfiles: curves.json report.json\n");
  EXPECT_EQ(internal::RegisteredTemporaries(), 0);
}

TEST(OutputTest, FolderOfOtherFilesIsNotReplaced) {
  const std::string mine = Fresh("user_folder");
  std::ofstream(mine + "/thesis.tex") << "precious";
  RTW_EXPECT_THROWS_MESSAGE(OutputFolder(mine, "test", nullptr), InputError,
                            "holds files that are not an rtwin output set");
  EXPECT_EQ(Read(mine + "/thesis.tex"), "precious");
}

// The policy is rtwin's marker only: a report.json does not make a folder
// rtwin's (before: a user's folder with a report.json, or one whose
// report.json is a device, was replaced).
TEST(OutputTest, ReportJsonWithoutTheMarkerIsNotRtwins) {
  const std::string mine = Fresh("report_only");
  std::ofstream(mine + "/report.json") << "my notes";
  std::ofstream(mine + "/thesis.tex") << "precious";
  RTW_EXPECT_THROWS_MESSAGE(OutputFolder(mine, "test", nullptr), InputError,
                            "holds files that are not an rtwin output set \\(no \\.rtwin-output "
                            "marker\\)");
  EXPECT_EQ(Names(mine), (std::vector<std::string>{"report.json", "thesis.tex"}));
  const std::string dev = Fresh("report_device");
  ASSERT_EQ(symlink("/dev/null", (dev + "/report.json").c_str()), 0);
  RTW_EXPECT_THROWS_MESSAGE(OutputFolder(dev, "test", nullptr), InputError, "not an rtwin output set");
  EXPECT_TRUE(fs::is_symlink(dev + "/report.json"));
  // A marker that is not a regular file is no marker either.
  const std::string fake = Fresh("marker_link");
  std::ofstream(fake + "/thesis.tex") << "precious";
  ASSERT_EQ(symlink("/dev/null", (fake + "/.rtwin-output").c_str()), 0);
  RTW_EXPECT_THROWS_MESSAGE(OutputFolder(fake, "test", nullptr), InputError, "not an rtwin output set");
  EXPECT_EQ(Read(fake + "/thesis.tex"), "precious");
}

// What another program drew into the temporary folder (a plot script's
// PNGs) is committed with the set and listed in the marker after the
// registered files.
TEST(OutputTest, FilesOthersWroteAreCommittedAndListed) {
  const std::string out = Fresh("others") + "/set";
  {
    OutputFolder f(out, "test", nullptr);
    std::ofstream(f.File("report.json")) << "r";
    std::ofstream(f.temporary_path() + "/b.png") << "b";
    std::ofstream(f.temporary_path() + "/a.png") << "a";
    f.Commit();
  }
  EXPECT_EQ(Read(out + "/.rtwin-output"), "rtwin output set written by: test\nfiles: report.json a.png b.png\n");
}

// The child writes part of an output set, then is killed by `sig`: the
// handler must remove its temporary files and folder and leave the previous
// set as it was.
void KilledWhileWriting(int sig) {
  const std::string root = Fresh(fmt::format("signal_{}", sig));
  const std::string out = root + "/result";
  {
    OutputFolder f(out, "test", nullptr);
    std::ofstream(f.File("report.json")) << "old";
    f.Commit();
  }
  const std::string single = root + "/single.csv";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    OutputFolder f(out, "test", nullptr);
    std::ofstream(f.File("report.json")) << "half";
    std::ofstream(f.File("joints_left.csv")) << "half";
    AtomicFile a(single, nullptr);
    a.stream() << "half" << std::flush;
    // Written by others: a file not registered (a plot's PNG, ffmpeg's
    // video) and a child still writing; both used to stay.
    std::ofstream(f.temporary_path() + "/video.mp4.tmp-1") << "half";
    fs::create_directories(f.temporary_path() + "/sub");
    std::ofstream(f.temporary_path() + "/sub/x.png") << "half";
    std::string script = fmt::format(
        "while :; do echo x >> {}/late.txt 2>/dev/null || true; sleep 0.01; done", root);
    char* argv[] = {const_cast<char*>("sh"), const_cast<char*>("-c"), script.data(), nullptr};
    pid_t child = 0;
    if (SpawnChild(&child, "sh", nullptr, argv) != 0) _exit(9);
    while (!fs::exists(root + "/late.txt")) usleep(1000);
    raise(sig);
    _exit(0);  // not reached
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), sig);
  // The child was killed before the handler returned: nothing grows after.
  const auto size = fs::file_size(root + "/late.txt");
  usleep(100000);
  EXPECT_EQ(fs::file_size(root + "/late.txt"), size);
  fs::remove(root + "/late.txt");
  EXPECT_EQ(Names(root), std::vector<std::string>{"result"});  // no *.tmp-PID anywhere
  EXPECT_EQ(Names(out), (std::vector<std::string>{".rtwin-output", "report.json"}));
  EXPECT_EQ(Read(out + "/report.json"), "old");
}

TEST(OutputTest, SigintRemovesTemporaries) { KilledWhileWriting(SIGINT); }
TEST(OutputTest, SigtermRemovesTemporaries) { KilledWhileWriting(SIGTERM); }

}  // namespace
}  // namespace rtw
