// Provenance: SHA-256 against the FIPS 180-2 vectors, the start time's
// format, the inputs of a folder, the injection into JSON reports and
// OutputFolder/AtomicFile carrying the provenance they are given, on any
// thread.
#include "rtwin/src/base/provenance.h"

#include <unistd.h>

#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "rtwin/src/base/output.h"
#include "tests/test_support.h"

namespace rtw {
namespace provenance_test {  // named: the test files share one unity build
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Fresh(const std::string& name) {
  const std::string dir =
      fmt::format("{}provenance_{}_{}", ::testing::TempDir(), static_cast<long>(getpid()), name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string Read(const std::string& path) {
  std::stringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

void Write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

Provenance Sample() {
  Provenance p;
  p.command = {"rtwin", "replay", "t.csv"};
  p.started_utc = UtcNowIso8601();
  p.seeds["seed"] = 7;
  return p;
}

TEST(Sha256, MatchesTheStandardVectors) {
  EXPECT_EQ(Sha256OfBytes(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256OfBytes("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const std::string dir = Fresh("sha");
  // One million 'a' (FIPS 180-2 appendix B.3); and 3 MiB, over several read blocks.
  Write(dir + "/a", std::string(1000000, 'a'));
  EXPECT_EQ(Sha256OfFile(dir + "/a"), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  std::string big(3 << 20, 'x');
  for (std::size_t k = 0; k < big.size(); k += 4097) big[k] = static_cast<char>(k % 251);
  Write(dir + "/big", big);
  EXPECT_EQ(Sha256OfFile(dir + "/big"), Sha256OfBytes(big));
  EXPECT_THROW(Sha256OfFile(dir + "/missing"), std::runtime_error);
}

TEST(Provenance, StartTimeIsUtcIso8601Now) {
  const std::string t = UtcNowIso8601();
  ASSERT_TRUE(std::regex_match(t, std::regex(R"(\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}\.\d{3}Z)"))) << t;
  std::tm tm {};
  ASSERT_NE(strptime(t.c_str(), "%Y-%m-%dT%H:%M:%S", &tm), nullptr);
  EXPECT_LE(std::abs(std::difftime(timegm(&tm), std::time(nullptr))), 5.0) << t;
}

TEST(Provenance, VersionAndGitDescribe) {
  EXPECT_FALSE(RtwinVersion().empty());
  // Configured from a checkout with git on PATH: the describe is there.
  if (fs::exists(std::string(RTW_SOURCE_DIR) + "/.git") && std::system("git --version >/dev/null 2>&1") == 0) {
    EXPECT_FALSE(GitDescribe().empty());
  }
  const json j = ProvenanceJson(Sample());
  EXPECT_EQ(j["rtwin_version"], RtwinVersion());
  EXPECT_EQ(j["git_describe"].is_null(), GitDescribe().empty());
  EXPECT_EQ(j["seeds"]["seed"], 7);
  EXPECT_EQ(j["command"][1], "replay");
}

TEST(Provenance, FolderInputsAreItsFilesSortedAndBounded) {
  const std::string dir = Fresh("inputs");
  fs::create_directories(dir + "/trial/sub");
  fs::create_directories(dir + "/trial/out.tmp-1");
  Write(dir + "/trial/b.csv", "b");
  Write(dir + "/trial/sub/a.csv", "a");
  Write(dir + "/trial/.hidden", "h");
  Write(dir + "/trial/out.tmp-1/x", "x");
  Provenance p;
  EXPECT_EQ(AddProvenanceInput(&p, dir + "/trial"), 2);
  ASSERT_EQ(p.inputs.size(), 2u);
  EXPECT_EQ(p.inputs[0].path, dir + "/trial/b.csv");
  EXPECT_EQ(p.inputs[1].path, dir + "/trial/sub/a.csv");
  EXPECT_EQ(p.inputs[1].bytes, 1u);
  EXPECT_EQ(p.inputs[1].sha256, Sha256OfBytes("a"));
  EXPECT_EQ(AddProvenanceInput(&p, dir + "/trial/b.csv"), 0);  // listed already
  EXPECT_EQ(AddProvenanceInput(&p, dir + "/none"), 0);
  Provenance q;
  EXPECT_EQ(AddProvenanceInput(&q, dir + "/trial", 1), 1);
}

TEST(Provenance, InjectedFirstWithTheFilesIndentation) {
  const std::string dir = Fresh("inject");
  const json block = ProvenanceJson(Sample());
  const json report = {{"a", 1}, {"b", {{"c", {1, 2}}}}};
  Write(dir + "/pretty.json", report.dump(2) + "\n");
  Write(dir + "/compact.json", report.dump());
  Write(dir + "/empty.json", "{}\n");
  Write(dir + "/list.json", "[1, 2]\n");
  Write(dir + "/broken.json", "{\"a\": ");
  Write(dir + "/has.json", R"({"provenance": 1})");
  for (const char* name : {"pretty", "compact", "empty"}) {
    const std::string path = fmt::format("{}/{}.json", dir, name);
    ASSERT_TRUE(InjectProvenance(path, block)) << name;
    const json got = json::parse(Read(path));
    EXPECT_EQ(got["provenance"], block) << name;
    json rest = got;
    rest.erase("provenance");
    EXPECT_EQ(rest, std::string(name) == "empty" ? json::object() : report) << name;
  }
  const std::string pretty = Read(dir + "/pretty.json");
  EXPECT_EQ(pretty.rfind("{\n  \"provenance\": {\n    \"command\": [", 0), 0u) << pretty.substr(0, 80);
  EXPECT_NE(pretty.find("\n  \"a\": 1,"), std::string::npos);
  EXPECT_EQ(Read(dir + "/compact.json").rfind("{\"provenance\":{", 0), 0u);
  for (const char* name : {"list", "broken", "has"}) {
    const std::string path = fmt::format("{}/{}.json", dir, name);
    const std::string before = Read(path);
    EXPECT_FALSE(InjectProvenance(path, block)) << name;
    EXPECT_EQ(Read(path), before) << name;
  }
}

TEST(Provenance, ArgumentsThatAreNotUtf8AreReplaced) {
  const std::string dir = Fresh("utf8");
  Provenance p = Sample();
  p.command.push_back("name_\xFF.csv");
  OutputFolder folder(dir + "/out", "test", &p);
  Write(folder.File("report.json"), "{\"x\": 1}");
  folder.Commit();
  EXPECT_EQ(json::parse(Read(dir + "/out/report.json"))["provenance"]["command"][3], "name_\xEF\xBF\xBD.csv");
}

TEST(Provenance, OutputFolderAndAtomicFileCarryWhatTheyAreGiven) {
  const std::string dir = Fresh("folder");
  {
    const Provenance p = Sample();
    OutputFolder folder(dir + "/out", "test", &p);
    Write(folder.File("report.json"), "{\n  \"x\": 1\n}\n");
    Write(folder.File("rows.json"), "[1]\n");
    Write(folder.File(".plot_data.json"), "{\"y\": 2}");
    Write(folder.File("t.csv"), "a\n1\n");
    folder.Commit();
    AtomicFile stats(dir + "/stats.json", &p);
    stats.stream() << "{\"frames\": 3}";
    stats.Commit();
    AtomicFile csv(dir + "/joints.csv", &p);
    csv.stream() << "{\"not\": \"json\"}";
    csv.Commit();
  }
  const json report = json::parse(Read(dir + "/out/report.json"));
  EXPECT_EQ(report["provenance"]["command"][0], "rtwin");
  EXPECT_EQ(report["x"], 1);
  EXPECT_EQ(Read(dir + "/out/rows.json"), "[1]\n");
  EXPECT_EQ(Read(dir + "/out/.plot_data.json"), "{\"y\": 2}");
  EXPECT_EQ(Read(dir + "/out/t.csv"), "a\n1\n");
  EXPECT_EQ(json::parse(Read(dir + "/stats.json"))["provenance"]["seeds"]["seed"], 7);
  EXPECT_EQ(Read(dir + "/joints.csv"), "{\"not\": \"json\"}");
  // Given none: the files as written.
  OutputFolder plain(dir + "/plain", "test", nullptr);
  Write(plain.File("report.json"), "{\"x\": 1}");
  plain.Commit();
  EXPECT_EQ(Read(dir + "/plain/report.json"), "{\"x\": 1}");
}

// The provenance is an argument, not the thread's: reports made and
// committed on worker threads (as a frame worker or a pool's would) carry
// the one each was given, and one given none carries none.
TEST(Provenance, ReportsWrittenOnWorkerThreadsCarryTheirOwn) {
  const std::string dir = Fresh("workers");
  constexpr int kWorkers = 4;
  std::vector<Provenance> given(kWorkers, Sample());
  for (int k = 0; k < kWorkers; ++k) given[k].seeds["seed"] = 100 + k;
  std::vector<std::thread> workers;
  for (int k = 0; k < kWorkers; ++k) {
    workers.emplace_back([&, k] {
      const Provenance* p = k == kWorkers - 1 ? nullptr : &given[k];
      OutputFolder folder(fmt::format("{}/out{}", dir, k), "test", p);
      Write(folder.File("report.json"), "{\"k\": " + std::to_string(k) + "}");
      folder.Commit();
      AtomicFile stats(fmt::format("{}/stats{}.json", dir, k), p);
      stats.stream() << "{\"k\": " << k << "}";
      stats.Commit();
    });
  }
  for (std::thread& t : workers) t.join();
  for (int k = 0; k < kWorkers; ++k) {
    const json report = json::parse(Read(fmt::format("{}/out{}/report.json", dir, k)));
    const json stats = json::parse(Read(fmt::format("{}/stats{}.json", dir, k)));
    EXPECT_EQ(report["k"], k);
    EXPECT_EQ(stats["k"], k);
    if (k == kWorkers - 1) {
      EXPECT_FALSE(report.contains("provenance"));
      EXPECT_FALSE(stats.contains("provenance"));
    } else {
      EXPECT_EQ(report["provenance"], ProvenanceJson(given[k])) << k;
      EXPECT_EQ(stats["provenance"], ProvenanceJson(given[k])) << k;
    }
  }
}

// Made on one thread, committed on another: the block was taken when the
// folder was made, and the Provenance it came from may be gone by then.
TEST(Provenance, CopiedWhenTheFolderIsMade) {
  const std::string dir = Fresh("copied");
  std::optional<OutputFolder> folder;
  {
    const Provenance p = Sample();
    folder.emplace(dir + "/out", "test", &p);
  }
  Write(folder->File("report.json"), "{}");
  std::thread([&] { folder->Commit(); }).join();
  EXPECT_EQ(json::parse(Read(dir + "/out/report.json"))["provenance"]["seeds"]["seed"], 7);
}

}  // namespace
}  // namespace provenance_test
}  // namespace rtw
