#include "twin/model.h"

#include <cmath>
#include <mutex>

#include <fmt/format.h>

namespace rtw::twin {
namespace {

std::mutex g_mutex;
std::vector<std::string>* g_messages = nullptr;

void WarningHandler(const char* message) {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_messages == nullptr) g_messages = new std::vector<std::string>();
  g_messages->emplace_back(message);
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
    throw std::invalid_argument(fmt::format("{}: cannot load MuJoCo model: {}", name, error));
  }
  return ModelPtr(m);
}

}  // namespace

ModelPtr LoadModel(const std::string& path) {
  InstallWarningHandler();
  char error[1024] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
  return Finish(m, error, path);
}

ModelPtr LoadModelFromString(const std::string& xml, const std::string& name) {
  InstallWarningHandler();
  char error[1024] = "";
  SpecPtr spec(mj_parseXMLString(xml.c_str(), nullptr, error, sizeof error));
  if (spec == nullptr) return Finish(nullptr, error, name);
  mjModel* m = mj_compile(spec.get(), nullptr);
  if (m == nullptr) return Finish(nullptr, mjs_getError(spec.get()), name);
  return ModelPtr(m);
}

DataPtr MakeData(const mjModel* model) {
  mjData* d = mj_makeData(model);
  if (d == nullptr) throw std::runtime_error("mj_makeData failed (out of memory?)");
  return DataPtr(d);
}

void InstallWarningHandler() { mju_user_warning = &WarningHandler; }

std::vector<std::string> TakeWarningMessages() {
  std::lock_guard<std::mutex> lock(g_mutex);
  std::vector<std::string> out;
  if (g_messages != nullptr) out.swap(*g_messages);
  return out;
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
