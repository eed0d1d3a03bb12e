#include "rtwin/twin/model.h"

#include <atomic>
#include <cmath>
#include <mutex>
#include <utility>

#include <fmt/format.h>

namespace rtw::twin {
namespace {

// The warnings of the compile running on this thread (CompileSpec), if any.
thread_local std::vector<std::string>* t_compile_warnings = nullptr;
// What was installed before rtwin's handler, and the test fixtures' hook.
void (*g_previous_handler)(const char*) = nullptr;
std::atomic<void (*)(const char*)> g_text_hook{nullptr};

// MuJoCo's text of a warning. A compile's goes to that compile; any other
// (a step's: its mjData counts it, CheckState reads that) is dropped, or
// passed to the hook or to the handler installed before.
void WarningText(const char* message) {
  if (t_compile_warnings != nullptr) {
    t_compile_warnings->emplace_back(message);
    return;
  }
  if (auto* hook = g_text_hook.load()) {
    hook(message);
  } else if (g_previous_handler != nullptr) {
    g_previous_handler(message);
  }
}

const char* WarningName(int i) {
  switch (i) {
    case mjWARN_INERTIA: return "inertia too small";
    case mjWARN_CONTACTFULL: return "too many contacts";
    case mjWARN_CNSTRFULL: return "too many constraints";
    case mjWARN_BADQPOS: return "bad qpos (NaN or huge), simulation reset";
    case mjWARN_BADQVEL: return "bad qvel (NaN or huge), simulation reset";
    case mjWARN_BADQACC: return "bad qacc (NaN or huge), simulation reset";
    case mjWARN_BADCTRL: return "bad ctrl";
    default: return "warning";
  }
}

ModelPtr Finish(mjModel* m, const char* error, const std::string& name) {
  if (m == nullptr) {
    // MuJoCo's text, on one line: "XML Error: ...; Element 'flexcomp', line 1".
    std::string text = error;
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    for (std::size_t k = text.find('\n'); k != std::string::npos; k = text.find('\n', k)) text.replace(k, 1, "; ");
    throw std::invalid_argument(fmt::format("{}: cannot load MuJoCo model: {}", name, text));
  }
  return ModelPtr(m);
}

}  // namespace

ModelPtr CompileSpec(mjSpec* spec, const std::string& name, std::vector<std::string>* compile_warnings) {
  InstallWarningHandler();
  std::vector<std::string> warnings;
  t_compile_warnings = &warnings;
  mjModel* m = mj_compile(spec, nullptr);
  t_compile_warnings = nullptr;
  if (m == nullptr) return Finish(nullptr, mjs_getError(spec), name);
  ModelPtr model(m);
  if (mjs_isWarning(spec) && warnings.empty()) {
    const std::string text = mjs_getError(spec);
    warnings.push_back(text.empty() ? "(MuJoCo gave no text)" : text);
  }
  if (!warnings.empty() && compile_warnings == nullptr) {
    throw std::invalid_argument(fmt::format("{}: MuJoCo compiler warning: {}", name, warnings.front()));
  }
  if (compile_warnings != nullptr) {
    for (std::string& w : warnings) compile_warnings->push_back(std::move(w));
  }
  return model;
}

ModelPtr LoadModel(const std::string& path, std::vector<std::string>* compile_warnings) {
  InstallWarningHandler();
  char error[1024] = "";
  SpecPtr spec(mj_parseXML(path.c_str(), nullptr, error, sizeof error));
  if (spec == nullptr) return Finish(nullptr, error, path);
  return CompileSpec(spec.get(), path, compile_warnings);
}

ModelPtr LoadModelFromString(const std::string& xml, const std::string& name,
                             std::vector<std::string>* compile_warnings) {
  InstallWarningHandler();
  char error[1024] = "";
  SpecPtr spec(mj_parseXMLString(xml.c_str(), nullptr, error, sizeof error));
  if (spec == nullptr) return Finish(nullptr, error, name);
  return CompileSpec(spec.get(), name, compile_warnings);
}

DataPtr MakeData(const mjModel* model) {
  mjData* d = mj_makeData(model);
  if (d == nullptr) throw std::runtime_error("mj_makeData failed (out of memory?)");
  return DataPtr(d);
}

void InstallWarningHandler() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (mju_user_warning != &WarningText) g_previous_handler = mju_user_warning;
    mju_user_warning = &WarningText;
  });
}

void SetWarningTextHook(void (*hook)(const char* message)) {
  InstallWarningHandler();
  g_text_hook.store(hook);
}

SimulationError::SimulationError(Fault fault)
    : std::runtime_error(fmt::format("at t = {:.4f} s: {}", fault.time_s, fault.cause)),
      fault_(std::move(fault)) {}

void CheckState(const mjModel* m, const mjData* d, std::optional<double> time) {
  const double t = time.value_or(d->time);
  for (int i = 0; i < mjNWARNING; ++i) {
    if (d->warning[i].number > 0) {
      throw SimulationError({t, fmt::format("MuJoCo warning: {} (info {}, {} time(s))",
                                            WarningName(i), d->warning[i].lastinfo,
                                            d->warning[i].number)});
    }
  }
  for (int i = 0; i < m->nq; ++i) {
    if (!std::isfinite(d->qpos[i])) {
      throw SimulationError({t, fmt::format("non-finite qpos[{}]", i)});
    }
  }
  for (int i = 0; i < m->nv; ++i) {
    if (!std::isfinite(d->qvel[i]) || !std::isfinite(d->qacc[i]) ||
        std::abs(d->qacc[i]) > 1e9) {
      const char* jname = mj_id2name(m, mjOBJ_JOINT, m->dof_jntid[i]);
      throw SimulationError({t, fmt::format("unstable dof {} (joint '{}'): qvel {:.3g}, qacc {:.3g}",
                                            i, jname ? jname : "?", d->qvel[i], d->qacc[i])});
    }
  }
}

void StepChecked(const mjModel* m, mjData* d) {
  const double t = d->time + m->opt.timestep;
  mj_step(m, d);
  CheckState(m, d, t);
}

std::vector<double> RequireNumeric(const mjModel* m, const std::string& name, int size) {
  const int id = RequireId(m, mjOBJ_NUMERIC, name);
  if (m->numeric_size[id] != size) {
    throw std::invalid_argument(fmt::format("custom numeric '{}' has {} values, expected {}", name,
                                            m->numeric_size[id], size));
  }
  const double* p = m->numeric_data + m->numeric_adr[id];
  return std::vector<double>(p, p + size);
}

int RequireId(const mjModel* m, mjtObj type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) {
    throw std::invalid_argument(fmt::format("model has no {} named '{}'",
                                            mju_type2Str(type), name));
  }
  return id;
}

}  // namespace rtw::twin
