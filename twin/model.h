// RAII ownership of MuJoCo models and data, loading with the error buffer
// checked, and one handler for every MuJoCo warning.
#ifndef RTW_TWIN_MODEL_H_
#define RTW_TWIN_MODEL_H_

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

namespace rtw::twin {

// A simulation stopped because MuJoCo raised a warning or the state went bad
// (NaN, huge accelerations). what() says what and at which simulated time.
class SimulationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Compiles an MJCF file. Throws std::invalid_argument with MuJoCo's message
// (file and element) when it does not load.
ModelPtr LoadModel(const std::string& path);
// Compiles MJCF text (tests); `name` labels errors.
ModelPtr LoadModelFromString(const std::string& xml, const std::string& name = "xml");

DataPtr MakeData(const mjModel* model);

// Routes mju_user_warning to rtwin's handler, which records each message;
// idempotent. MuJoCo's per-step warnings also land in mjData::warning.
void InstallWarningHandler();
// Messages recorded by the handler since the last call (and clears them).
std::vector<std::string> TakeWarningMessages();

// Throws SimulationError if mjData holds any warning, a non-finite qpos, qvel
// or qacc, or |qacc| beyond 1e9, naming the problem and d->time.
void CheckState(const mjModel* model, const mjData* data);

// mj_step followed by CheckState.
void StepChecked(const mjModel* model, mjData* data);

// Ids by name, throwing std::invalid_argument naming the missing element.
int RequireId(const mjModel* model, mjtObj type, const std::string& name);

}  // namespace rtw::twin

#endif  // RTW_TWIN_MODEL_H_
