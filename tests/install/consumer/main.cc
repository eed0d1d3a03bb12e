// Uses the installed rtwin: the reference geometry's IK (rtw::core) and the
// installed arm model stepped by MuJoCo (rtw::twin). Prints one line; exits 1
// on any failure.
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include "rtwin/src/geometry.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer ARM_XML\n");
    return 2;
  }
  try {
    const rtw::SlaveGeometry g = rtw::ReferenceGeometry();
    rtw::twin::ModelPtr m = rtw::twin::LoadModel(argv[1]);
    rtw::twin::DataPtr d = rtw::twin::MakeData(m.get());
    const rtw::twin::ArmBinding arm = rtw::twin::BindArm(m.get(), "");
    const rtw::SlaveGeometry from_model = rtw::twin::GeometryFromModel(m.get(), arm);
    for (int i = 0; i < 100; ++i) rtw::twin::StepChecked(m.get(), d.get());
    const double diff = (from_model.p_BoA_B[0] - g.p_BoA_B[0]).norm();
    std::printf("consumer: nq %d, 100 steps to t = %.3f s, geometry difference %.3g m\n", m->nq,
                d->time, diff);
    return diff < 1e-9 && std::abs(d->time - 0.1) < 1e-9 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
