// RAII ownership of MuJoCo models and data, loading with the error buffer
// checked, and MuJoCo's warnings captured where they belong: a compiler
// warning with the compile it came from (CompileSpec, LoadModel: MuJoCo's
// text of it, captured on the compiling thread), a warning of a step in its
// mjData (mjData::warning, CheckState). No global buffer: any other text on
// MuJoCo's channel (mju_user_warning) is dropped, or passed on to a test
// fixture's hook (SetWarningTextHook).
#ifndef RTW_TWIN_MODEL_H_
#define RTW_TWIN_MODEL_H_

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

namespace rtw::twin {

// What stopped a run, and when (docs/twin.md, "Faults during a run").
struct Fault {
  double time_s = 0;  // simulated time of the step that failed (s)
  std::string cause;  // e.g. "MuJoCo warning: bad ctrl (info 0, 1 time(s))"
};

// A simulation stopped because MuJoCo raised a warning or the state went bad
// (NaN, huge accelerations). what() is "at t = <time> s: <cause>".
class SimulationError : public std::runtime_error {
 public:
  explicit SimulationError(Fault fault);
  const Fault& fault() const { return fault_; }

 private:
  Fault fault_;
};

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
struct SpecDeleter {
  void operator()(mjSpec* s) const { mj_deleteSpec(s); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;
using SpecPtr = std::unique_ptr<mjSpec, SpecDeleter>;

// Compiles an MJCF file. Throws std::invalid_argument with MuJoCo's message
// (file and element) when it does not load. A compiler warning is appended
// to `compile_warnings` when given, and is an error (std::invalid_argument
// naming the file) when not: a bundled model compiles without one.
ModelPtr LoadModel(const std::string& path, std::vector<std::string>* compile_warnings = nullptr);
// Compiles MJCF text (tests); `name` labels errors; warnings as LoadModel.
ModelPtr LoadModelFromString(const std::string& xml, const std::string& name = "xml",
                             std::vector<std::string>* compile_warnings = nullptr);
// Compiles an edited spec; `name` labels errors ("<name>: cannot compile
// MuJoCo model: ..."); warnings as LoadModel.
ModelPtr CompileSpec(mjSpec* spec, const std::string& name,
                     std::vector<std::string>* compile_warnings = nullptr);

DataPtr MakeData(const mjModel* model);

// Routes MuJoCo's warning text (mju_user_warning) to rtwin's handler, which
// gives a compile's text to that compile and otherwise drops it (passes it to
// the hook below, or to a handler the program installed before), so MuJoCo
// neither prints it nor appends it to MUJOCO_LOG.TXT. Idempotent and
// thread-safe; the loaders call it.
void InstallWarningHandler();
// For test fixtures (tests/test_support.h fails a test on any warning): a
// function called with MuJoCo's text of every warning no compile claimed,
// from the thread that raised it; nullptr to stop. Library code never sets it.
void SetWarningTextHook(void (*hook)(const char* message));

// Throws SimulationError if mjData holds any warning, a non-finite qpos, qvel
// or qacc, or |qacc| beyond 1e9, naming the problem and `time` (default
// d->time; MuJoCo's automatic reset after a bad qpos/qvel/qacc sets d->time
// to 0, so callers that step pass the time of the step).
void CheckState(const mjModel* model, const mjData* data,
                std::optional<double> time = std::nullopt);

// mj_step followed by CheckState with the time the step was to reach.
void StepChecked(const mjModel* model, mjData* data);

// Ids by name, throwing std::invalid_argument naming the missing element.
int RequireId(const mjModel* model, mjtObj type, const std::string& name);
// The values of the custom numeric `name`, which must have `size` of them
// (std::invalid_argument otherwise).
std::vector<double> RequireNumeric(const mjModel* model, const std::string& name, int size);

}  // namespace rtw::twin

#endif  // RTW_TWIN_MODEL_H_
