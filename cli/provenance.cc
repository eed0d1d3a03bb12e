#include "cli/provenance.h"

#include <charconv>
#include <cstdint>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace rtw::cli {
namespace {

namespace fs = std::filesystem;

// Options whose values are outputs (or the plots' interpreter), never inputs.
bool NotAnInput(const std::string& name) {
  return name.rfind("--out", 0) == 0 || name == "--stats" || name == "--urdf" || name == "--python";
}

void AddOptionsOf(CLI::App& app, Provenance* p) {
  // capture_default_str reads the bound variable: after parsing, the value
  // the command runs with (given, or its default).
  for (CLI::Option* opt : app.get_options()) {
    // get_name() is empty for a hidden option: the long name, else the
    // positional's.
    const std::string name = opt->get_lnames().empty() ? opt->get_name(true) : "--" + opt->get_lnames().front();
    if (name == "--help" || name == "--help-all" || name == "--version") continue;
    std::vector<std::string> values = opt->results();
    if (opt->count() == 0) {
      opt->capture_default_str();
      if (!opt->get_default_str().empty()) values = {opt->get_default_str()};
    }
    if (name.find("seed") != std::string::npos && !values.empty()) {
      std::string key = name;
      key.erase(0, key.find_first_not_of('-'));
      std::uint64_t v = 0;
      const std::string& text = values.front();
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
      if (ec == std::errc() && end == text.data() + text.size()) {
        p->seeds[key] = v;
      } else {
        p->seeds[key] = text;
      }
    }
    if (NotAnInput(name)) continue;
    for (const std::string& v : values) {
      std::error_code ec;
      if (!v.empty() && fs::exists(v, ec)) AddProvenanceInput(p, v);
    }
  }
  for (CLI::App* sub : app.get_subcommands()) AddOptionsOf(*sub, p);
}

}  // namespace

Provenance CommandProvenance(CLI::App& app, int argc, char** argv) {
  Provenance p;
  p.started_utc = UtcNowIso8601();
  p.command.assign(argv, argv + argc);
  AddOptionsOf(app, &p);
  return p;
}

}  // namespace rtw::cli
