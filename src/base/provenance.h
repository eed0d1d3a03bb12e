// Provenance of an rtwin output set (docs/formats.md, "Provenance"): the
// command that made it, rtwin's version (and `git describe` of the checkout
// it was built from), when it started (UTC), every input file with its size
// and SHA-256, and the seeds. Front ends (the CLI, the Python module) build a
// Provenance from what they were asked and pass it, as a `const Provenance*`
// (nullptr: none), to the library calls that write reports, which hand it to
// their OutputFolder or AtomicFile (src/base/output.h): that puts it, as
// "provenance", into each top-level JSON object file it commits, whichever
// thread writes. No state is kept per thread or process; libraries never see
// argv.
#ifndef RTW_SRC_BASE_PROVENANCE_H_
#define RTW_SRC_BASE_PROVENANCE_H_

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rtw {

struct ProvenanceInput {
  std::string path;    // as given (relative paths stay relative)
  std::uintmax_t bytes = 0;
  std::string sha256;  // 64 lowercase hex digits
};

struct Provenance {
  // The command line (argv), or for the Python module the call,
  // e.g. {"rtwin.replay(trial='t1', out='o')"}.
  std::vector<std::string> command;
  std::string started_utc;  // ISO 8601, UTC: "2026-12-24T11:57:18.123Z"
  std::vector<ProvenanceInput> inputs;
  // Option or argument name ("seed") -> value, for every seed of the run.
  nlohmann::json seeds = nlohmann::json::object();
};

// rtwin's version ("0.1.0") and `git describe --always --dirty --tags` of
// the source tree at configure time (empty when not built from a checkout);
// both from the one generated source of the build (build_info.cc.in).
const std::string& RtwinVersion();
const std::string& GitDescribe();

// The current time, UTC, ISO 8601 with milliseconds and a "Z".
std::string UtcNowIso8601();

// SHA-256 of the file's bytes, lowercase hex (OpenSSL's EVP API); throws
// std::runtime_error naming the path when it cannot be read.
std::string Sha256OfFile(const std::string& path);
// SHA-256 of `bytes` (tests, in-memory inputs).
std::string Sha256OfBytes(const std::string& bytes);

// Adds `path` to p->inputs: a regular file as itself; a folder as the
// regular files in it (recursively, sorted, at most `max_files`; hidden
// names and rtwin's own temporary folders skipped); anything else, and a
// path already listed, is ignored. Returns the number of files added.
int AddProvenanceInput(Provenance* p, const std::string& path, int max_files = 256);

// The JSON block: {"command", "rtwin_version", "git_describe" (null when
// none), "started_utc", "inputs": [{"path", "bytes", "sha256"}], "seeds"}.
nlohmann::json ProvenanceJson(const Provenance& p);

// Puts `"provenance": block` into the JSON file at `path` as its first key,
// text otherwise untouched (indentation follows the file's). Returns false,
// leaving the file alone, when it is not a JSON object or already has a
// top-level "provenance"; throws std::runtime_error on a read/write error.
bool InjectProvenance(const std::string& path, const nlohmann::json& block);

}  // namespace rtw

#endif  // RTW_SRC_BASE_PROVENANCE_H_
