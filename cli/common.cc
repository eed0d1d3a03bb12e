#include "cli/common.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/output.h"
#include "rtwin/src/geometry_io.h"

extern char** environ;

namespace rtw::cli {
namespace {

namespace fs = std::filesystem;

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::string(v) : std::string();
}

}  // namespace

void AddGeometryOption(CLI::App* command, std::string* path) {
  command->add_option("--geometry", *path,
                      "Slave geometry JSON (docs/formats.md); default: the "
                      "built-in reference geometry");
}

SlaveGeometry ActiveGeometry(const std::string& path) {
  return path.empty() ? ReferenceGeometry() : LoadGeometry(path);
}

std::string ResourceDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the rtwin executable: " + ec.message());
  const fs::path bin = exe.parent_path();
  for (const fs::path& dir : {bin / "share" / "rtwin", bin.parent_path() / "share" / "rtwin"}) {
    if (fs::is_directory(dir, ec)) return dir.string();
  }
  throw std::runtime_error(fmt::format(
      "no bundled resources next to {} (expected {}/share/rtwin or {}/share/rtwin); "
      "set RTWIN_MJCF_DIR and RTWIN_SCRIPTS_DIR",
      exe.string(), bin.string(), bin.parent_path().string()));
}

std::string MjcfDir() {
  const std::string dir = Env("RTWIN_MJCF_DIR");
  return dir.empty() ? ResourceDir() + "/mjcf/rtw" : dir;
}

std::string DefaultScene() { return MjcfDir() + "/scene.xml"; }
std::string DefaultBimanualScene() { return MjcfDir() + "/scene_bimanual.xml"; }
std::string DefaultArm() { return MjcfDir() + "/rtw_arm.xml"; }

std::string PlotPython(const std::string& python_option) {
  if (!python_option.empty()) return python_option;
  if (std::string p = Env("RTWIN_PYTHON"); !p.empty()) return p;
  const std::string venv = ResourceDir() + "/venv/bin/python";
  if (access(venv.c_str(), X_OK) == 0) return venv;
  return "/usr/bin/python3";
}

std::string ScriptPath(const std::string& name) {
  const std::string dir = Env("RTWIN_SCRIPTS_DIR");
  return (dir.empty() ? ResourceDir() + "/scripts" : dir) + "/" + name;
}

bool RunPlotScript(const std::string& python, const std::string& script,
                   const std::vector<std::string>& args, std::string* why) {
  if (access(python.c_str(), X_OK) != 0) {
    *why = fmt::format("no Python interpreter at {} (set RTWIN_PYTHON)", python);
    return false;
  }
  if (access(script.c_str(), R_OK) != 0) {
    *why = fmt::format("plot script {} not found (set RTWIN_SCRIPTS_DIR)", script);
    return false;
  }
  std::vector<std::string> argv_s = {python, script};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The script reports on stderr only; stdout stays the command's.
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, STDERR_FILENO, STDOUT_FILENO);
  pid_t pid = 0;
  // Registered: on a signal it is killed and reaped before the temporary
  // folder it draws into is removed.
  const int rc = SpawnChild(&pid, python.c_str(), &actions, argv.data());
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    *why = fmt::format("cannot start {}: {}", python, std::strerror(rc));
    return false;
  }
  int status = 0;
  if (WaitChild(pid, &status) < 0) {
    *why = fmt::format("waiting for the plot script: {}", std::strerror(errno));
    return false;
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return true;
  if (WIFEXITED(status) && WEXITSTATUS(status) == 3) {
    *why = fmt::format("matplotlib is not available to {}", python);
  } else {
    *why = WIFEXITED(status) ? fmt::format("the plot script failed (exit {})", WEXITSTATUS(status))
                             : "the plot script was killed";
  }
  return false;
}

std::string FlagOfField(const std::string& field) {
  if (field == "nx" || field == "ny") return "--mesh";
  std::string name = field;
  for (const char* unit : {"_hz", "_s", "_m", "_n", "_pa"}) {
    const std::size_t n = std::char_traits<char>::length(unit);
    if (name.size() > n + 1 && name.compare(name.size() - n, n, unit) == 0) {
      name.resize(name.size() - n);
      break;
    }
  }
  std::string flag = "--" + name;
  for (char& c : flag) {
    if (c == '_') c = '-';
  }
  return flag;
}

namespace {

// The error of `text` as the value of a numeric option of CLI11 type name
// `type` ("INT", "UINT", "FLOAT"); empty when it is a valid value.
std::string NumericValueError(const std::string& type, const std::string& text) {
  if (text.empty()) return "must not be empty";
  if (type == "INT" || type == "UINT") {
    std::size_t start = text[0] == '+' ? 1 : 0;
    if (type == "INT" && text[0] == '-') start = 1;
    if (type == "UINT" && text[0] == '-') return fmt::format("must be >= 0 (got '{}')", text);
    const bool digits = start < text.size() &&
                        std::all_of(text.begin() + static_cast<std::ptrdiff_t>(start), text.end(),
                                    [](unsigned char c) { return std::isdigit(c) != 0; });
    if (!digits) return fmt::format("must be a decimal integer (got '{}')", text);
    const char* first = text.data() + (text[0] == '+' ? 1 : 0);
    const char* last = text.data() + text.size();
    std::errc ec;
    if (type == "INT") {
      std::int64_t v = 0;
      ec = std::from_chars(first, last, v).ec;
    } else {
      std::uint64_t v = 0;
      ec = std::from_chars(first, last, v).ec;
    }
    if (ec != std::errc()) return fmt::format("integer out of range (got '{}')", text);
    return "";
  }
  // FLOAT: what parses as a number must be finite; what does not parse is
  // left to CLI11's own conversion error.
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() + text.size() && !std::isfinite(v)) {
    return fmt::format("must be a finite number (got '{}')", text);
  }
  if (end == text.c_str() + text.size() && errno == ERANGE && v != 0.0) {
    return fmt::format("must be a finite number (got '{}')", text);
  }
  return "";
}

}  // namespace

CLI::Validator PositiveUpTo(double max) {
  return CLI::Validator(
      [max](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size()) return fmt::format("must be a number (got '{}')", text);
        if (!(v > 0 && v <= max)) return fmt::format("must be in (0, {:g}] (got {:g})", max, v);
        return "";
      },
      fmt::format("(0, {:g}]", max), "PositiveUpTo");
}

void GuardNumericOptions(CLI::App* app) {
  for (CLI::Option* opt : app->get_options()) {
    // The type name, less the descriptions of the option's validators.
    std::string type = opt->get_type_name();
    type = type.substr(0, type.find(':'));
    if (type == "TEXT") {
      opt->check(CLI::Validator(
          [](std::string& text) -> std::string {
            return text.empty() ? "must not be empty (leave the option out for its default)" : "";
          },
          "", "nonempty"));
      continue;
    }
    if (type != "INT" && type != "UINT" && type != "FLOAT") continue;
    opt->check(CLI::Validator(
        [type](std::string& text) { return NumericValueError(type, text); }, "", "numeric"));
  }
  for (CLI::App* sub : app->get_subcommands([](CLI::App*) { return true; })) GuardNumericOptions(sub);
}

}  // namespace rtw::cli
