#include "rtwin/src/base/provenance.h"

#include <openssl/evp.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

namespace rtw {

namespace build_info {
extern const char kVersion[];
extern const char kGitDescribe[];
}  // namespace build_info

namespace {

namespace fs = std::filesystem;

struct MdCtxFree {
  void operator()(EVP_MD_CTX* c) const { EVP_MD_CTX_free(c); }
};
using MdCtx = std::unique_ptr<EVP_MD_CTX, MdCtxFree>;

MdCtx NewSha256() {
  MdCtx ctx(EVP_MD_CTX_new());
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("SHA-256: cannot initialise OpenSSL's digest");
  }
  return ctx;
}

std::string Finish(EVP_MD_CTX* ctx) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  if (EVP_DigestFinal_ex(ctx, md, &n) != 1) throw std::runtime_error("SHA-256: digest failed");
  std::string hex;
  hex.reserve(2 * n);
  for (unsigned int k = 0; k < n; ++k) hex += fmt::format("{:02x}", md[k]);
  return hex;
}

bool Listed(const Provenance& p, const std::string& path) {
  return std::any_of(p.inputs.begin(), p.inputs.end(),
                     [&](const ProvenanceInput& i) { return i.path == path; });
}

bool Skipped(const fs::path& name) {
  const std::string n = name.filename().string();
  return n.empty() || n[0] == '.' || n.find(".tmp-") != std::string::npos;
}

}  // namespace

const std::string& RtwinVersion() {
  static const std::string v = build_info::kVersion;
  return v;
}

const std::string& GitDescribe() {
  static const std::string v = build_info::kGitDescribe;
  return v;
}

std::string UtcNowIso8601() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm {};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:03d}Z", buf, static_cast<int>(ms));
}

std::string Sha256OfBytes(const std::string& bytes) {
  MdCtx ctx = NewSha256();
  if (EVP_DigestUpdate(ctx.get(), bytes.data(), bytes.size()) != 1) throw std::runtime_error("SHA-256: digest failed");
  return Finish(ctx.get());
}

std::string Sha256OfFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot read for its SHA-256: {}", path, std::strerror(errno)));
  MdCtx ctx = NewSha256();
  std::vector<char> buf(std::size_t{1} << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    if (n > 0 && EVP_DigestUpdate(ctx.get(), buf.data(), static_cast<std::size_t>(n)) != 1) {
      throw std::runtime_error("SHA-256: digest failed");
    }
  }
  if (in.bad()) throw std::runtime_error(fmt::format("{}: read error while hashing", path));
  return Finish(ctx.get());
}

int AddProvenanceInput(Provenance* p, const std::string& path, int max_files) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  auto add = [&](const std::string& file) {
    if (Listed(*p, file)) return 0;
    std::error_code size_ec;
    const std::uintmax_t bytes = fs::file_size(file, size_ec);
    if (size_ec) return 0;
    p->inputs.push_back({file, bytes, Sha256OfFile(file)});
    return 1;
  };
  if (ec) return 0;
  if (fs::is_regular_file(st)) return add(path);
  if (!fs::is_directory(st)) return 0;
  std::vector<std::string> files;
  for (auto it = fs::recursive_directory_iterator(path, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (Skipped(it->path())) {
      if (it->is_directory(ec)) it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file(ec)) files.push_back(it->path().string());
  }
  std::sort(files.begin(), files.end());
  int added = 0;
  for (const std::string& f : files) {
    if (added >= max_files) break;
    added += add(f);
  }
  return added;
}

nlohmann::json ProvenanceJson(const Provenance& p) {
  nlohmann::json inputs = nlohmann::json::array();
  for (const ProvenanceInput& i : p.inputs) {
    inputs.push_back({{"path", i.path}, {"bytes", i.bytes}, {"sha256", i.sha256}});
  }
  return {{"command", p.command},
          {"rtwin_version", RtwinVersion()},
          {"git_describe", GitDescribe().empty() ? nlohmann::json(nullptr) : nlohmann::json(GitDescribe())},
          {"started_utc", p.started_utc},
          {"inputs", inputs},
          {"seeds", p.seeds}};
}

bool InjectProvenance(const std::string& path, const nlohmann::json& block) {
  std::string text;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(fmt::format("{}: cannot read: {}", path, std::strerror(errno)));
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) throw std::runtime_error(path + ": read error");
  }
  // A path in argv that is not UTF-8: U+FFFD, as in the reports' own text.
  constexpr auto kReplace = nlohmann::json::error_handler_t::replace;
  const nlohmann::json parsed = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!parsed.is_object() || parsed.contains("provenance")) return false;
  const std::size_t open = text.find('{');
  const std::size_t next = text.find_first_not_of(" \t\r\n", open + 1);
  std::string insert;
  if (text[next] == '}') {
    insert = "\"provenance\": " + block.dump(-1, ' ', false, kReplace);
  } else {
    const std::size_t line = text.rfind('\n', next);
    if (line != std::string::npos && line > open) {
      // Pretty-printed: the first key's indentation, and the block in it.
      const std::string indent = text.substr(line + 1, next - line - 1);
      std::string body = block.dump(static_cast<int>(indent.size()), ' ', false, kReplace);
      std::string shifted;
      for (char c : body) {
        shifted += c;
        if (c == '\n') shifted += indent;
      }
      insert = "\n" + indent + "\"provenance\": " + shifted + ",";
    } else {
      insert = "\"provenance\":" + block.dump(-1, ' ', false, kReplace) + ",";
    }
  }
  text.insert(open + 1, insert);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.flush();
  if (!out) throw std::runtime_error(fmt::format("{}: cannot write the provenance", path));
  return true;
}

}  // namespace rtw
