#include "rtwin/calibration/kinematic_model.h"

#include <stdexcept>

#include <ceres/jet.h>
#include <fmt/format.h>

#include "rtwin/src/kinematics_impl.h"  // SolveFk for the calibration's jet size

namespace rtw::calibration {
namespace {

std::string fmt_A(int i, const char* axis) { return fmt::format("A{}.{}", i + 1, axis); }
std::string fmt_U(int i, const char* axis) { return fmt::format("U{}.{}", i + 1, axis); }

std::vector<TangentParameter> MakeTangentParameters() {
  std::vector<TangentParameter> out;
  // A block's unit; the joint offsets are three leg lengths and an angle.
  const auto unit = [](int block, int index) -> const char* {
    switch (block) {
      case kGeometry: return "m";
      case kJointOffsets: return index < 3 ? "m" : "rad";
      case kMotorOffsets: return "rad";
      case kCoupling: return "1";  // wrist rad per motor rad
      case kRegistrationP: return "m";
      case kRegistrationQ: return "rad";  // rotation vector
      case kToolP: return "m";
      case kToolR: return "rad";  // rotation vector
    }
    return "";
  };
  const auto add = [&](const std::string& name, int block, int index) {
    out.push_back({name, block, index, unit(block, index)});
  };
  const char* d[] = {"d1", "d2", "d3", "d4"};
  for (int k = 0; k < 4; ++k) add(d[k], kGeometry, k);
  const char* xyz[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) add(fmt_A(i, xyz[k]), kGeometry, 4 + 3 * i + k);
  }
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) add(fmt_U(i, xyz[k]), kGeometry, 13 + 3 * i + k);
  }
  for (int k = 0; k < 3; ++k) add(std::string("fulcrum.") + xyz[k], kGeometry, 22 + k);
  for (int i = 0; i < 3; ++i) add("offset.leg" + std::to_string(i + 1), kJointOffsets, i);
  add("offset.gross_rotation", kJointOffsets, 3);
  for (int k = 0; k < 3; ++k) add("offset.motor" + std::to_string(k + 1), kMotorOffsets, k);
  const char* rows[] = {"yaw", "roll"};
  for (int r = 0; r < 2; ++r) {
    for (int k = 0; k < 3; ++k) {
      add(std::string("coupling.") + rows[r] + ".motor" + std::to_string(k + 1), kCoupling,
          3 * r + k);
    }
  }
  for (int k = 0; k < 3; ++k) add(std::string("registration.") + xyz[k], kRegistrationP, k);
  for (int k = 0; k < 3; ++k) {
    add(std::string("registration.r") + xyz[k], kRegistrationQ, k);
  }
  for (int k = 0; k < 3; ++k) add(std::string("tool.") + xyz[k], kToolP, k);
  for (int k = 0; k < 3; ++k) add(std::string("tool.r") + xyz[k], kToolR, k);
  return out;
}

}  // namespace

KinematicParameters NominalParameters(const SlaveGeometry& geometry,
                                      const Eigen::Matrix3d& coupling) {
  KinematicParameters p;
  p.geometry = geometry;
  p.coupling = coupling.topRows<2>();
  p.X_XB = Pose<double>::Identity();
  p.X_EM = Pose<double>::Translation(Eigen::Vector3d(0, 0, -geometry.wrist_to_tip));
  return p;
}

double* ParameterBlocks::block(int b) {
  return const_cast<double*>(static_cast<const ParameterBlocks*>(this)->block(b));
}

const double* ParameterBlocks::block(int b) const {
  switch (b) {
    case kGeometry: return geometry.data();
    case kJointOffsets: return joint_offsets.data();
    case kMotorOffsets: return motor_offsets.data();
    case kCoupling: return coupling.data();
    case kRegistrationP: return registration_p.data();
    case kRegistrationQ: return registration_q.data();
    case kToolP: return tool_p.data();
    case kToolR: return tool_r.data();
  }
  return nullptr;
}

ParameterBlocks ToBlocks(const KinematicParameters& p) {
  ParameterBlocks b;
  const SlaveGeometry& g = p.geometry;
  b.geometry[0] = g.d1;
  b.geometry[1] = g.d2;
  b.geometry[2] = g.d3;
  b.geometry[3] = g.d4;
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) {
      b.geometry[4 + 3 * i + k] = g.p_BoA_B[i][k];
      b.geometry[13 + 3 * i + k] = g.p_BoU_B[i][k];
    }
  }
  for (int k = 0; k < 3; ++k) b.geometry[22 + k] = g.X_BF.p[k];
  for (int i = 0; i < 3; ++i) b.joint_offsets[i] = p.leg_offset[i];
  b.joint_offsets[3] = p.gross_rotation_offset;
  for (int k = 0; k < 3; ++k) b.motor_offsets[k] = p.motor_offset[k];
  for (int r = 0; r < 2; ++r) {
    for (int k = 0; k < 3; ++k) b.coupling[3 * r + k] = p.coupling(r, k);
  }
  for (int k = 0; k < 3; ++k) b.registration_p[k] = p.X_XB.p[k];
  Eigen::Quaterniond q(p.X_XB.R);
  q.normalize();
  b.registration_q = {q.x(), q.y(), q.z(), q.w()};
  for (int k = 0; k < 3; ++k) b.tool_p[k] = p.X_EM.p[k];
  const Eigen::AngleAxisd aa(p.X_EM.R);
  const Eigen::Vector3d r = aa.angle() * aa.axis();
  for (int k = 0; k < 3; ++k) b.tool_r[k] = r[k];
  return b;
}

KinematicParameters FromBlocks(const ParameterBlocks& b, const KinematicParameters& base) {
  KinematicParameters p = base;
  p.geometry = GeometryFromBlock<double>(base.geometry, b.geometry.data());
  for (int i = 0; i < 3; ++i) p.leg_offset[i] = b.joint_offsets[i];
  p.gross_rotation_offset = b.joint_offsets[3];
  for (int k = 0; k < 3; ++k) p.motor_offset[k] = b.motor_offsets[k];
  for (int r = 0; r < 2; ++r) {
    for (int k = 0; k < 3; ++k) p.coupling(r, k) = b.coupling[3 * r + k];
  }
  const auto& q = b.registration_q;
  p.X_XB = Pose<double>::Make(Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized()
                                  .toRotationMatrix(),
                              Eigen::Vector3d(b.registration_p[0], b.registration_p[1],
                                              b.registration_p[2]));
  Eigen::Matrix3d R_EM;
  ceres::AngleAxisToRotationMatrix(b.tool_r.data(), ceres::ColumnMajorAdapter3x3(R_EM.data()));
  p.X_EM = Pose<double>::Make(R_EM, Eigen::Vector3d(b.tool_p[0], b.tool_p[1], b.tool_p[2]));
  return p;
}

const std::vector<TangentParameter>& TangentParameters() {
  static const std::vector<TangentParameter>* const kParams =
      new std::vector<TangentParameter>(MakeTangentParameters());
  return *kParams;
}

int TangentIndex(const std::string& name) {
  const auto& all = TangentParameters();
  for (std::size_t k = 0; k < all.size(); ++k) {
    if (all[k].name == name) return static_cast<int>(k);
  }
  return -1;
}

std::string ParameterUnit(const std::string& name) {
  if (name == "registration.rotation") return "1";
  const int k = TangentIndex(name);
  if (k < 0) throw std::invalid_argument("unknown kinematic parameter '" + name + "'");
  return TangentParameters()[k].unit;
}

std::vector<std::string> ReportedNames() {
  std::vector<std::string> out;
  for (const TangentParameter& t : TangentParameters()) {
    if (t.block == kRegistrationQ) {
      if (t.index == 0) out.push_back("registration.rotation");
      continue;
    }
    out.push_back(t.name);
  }
  return out;
}

template <typename T>
bool WristPose(const SlaveGeometry& base, const RecordingSample& s, const T* geometry,
               const T* offsets, const T* wrist, std::array<double, 3>* warm_start,
               Pose<T>* X_BE) {
  const SlaveGeometryT<T> g = GeometryFromBlock<T>(base, geometry);
  const std::array<T, 3> l{T(s.leg[0]) + offsets[0], T(s.leg[1]) + offsets[1],
                           T(s.leg[2]) + offsets[2]};
  const T t6 = T(s.gross_rotation) + offsets[3];
  FkOptions options;
  options.check_limits = false;
  if (warm_start != nullptr) options.warm_start = *warm_start;
  FkSolution<T> fk = SolveFk<T>(g, l, t6, wrist[0], wrist[1], options);
  if (fk.status != Status::kOk && warm_start != nullptr) {
    // A stale warm start can lead Newton astray; retry from the zero
    // configuration.
    options.warm_start.reset();
    fk = SolveFk<T>(g, l, t6, wrist[0], wrist[1], options);
  }
  if (fk.status != Status::kOk) return false;
  if (warm_start != nullptr) {
    for (int k = 0; k < 3; ++k) (*warm_start)[k] = Value(fk.q.t[k]);
  }
  *X_BE = g.X_BF * fk.X_FE;
  return true;
}

template bool WristPose<double>(const SlaveGeometry&, const RecordingSample&, const double*,
                                const double*, const double*, std::array<double, 3>*,
                                Pose<double>*);
template bool WristPose<WristJet>(const SlaveGeometry&, const RecordingSample&,
                                  const WristJet*, const WristJet*, const WristJet*,
                                  std::array<double, 3>*, Pose<WristJet>*);

bool PredictMarker(const KinematicParameters& p, const RecordingSample& s, Pose<double>* X_XM,
                   std::array<double, 3>* warm_start) {
  const ParameterBlocks b = ToBlocks(p);
  const std::array<double, 2> wrist =
      WristAngles<double>(s, b.motor_offsets.data(), b.coupling.data());
  Pose<double> X_BE;
  if (!WristPose<double>(p.geometry, s, b.geometry.data(), b.joint_offsets.data(), wrist.data(),
                         warm_start, &X_BE)) {
    return false;
  }
  *X_XM = p.X_XB * X_BE * p.X_EM;
  return true;
}

ModelJoints JointsOf(const KinematicParameters& p, const RecordingSample& s) {
  ModelJoints j;
  for (int i = 0; i < 3; ++i) j.l[i] = s.leg[i] + p.leg_offset[i];
  j.t6 = s.gross_rotation + p.gross_rotation_offset;
  Eigen::Vector3d motors;
  for (int k = 0; k < 3; ++k) motors[k] = s.motor[k] + p.motor_offset[k];
  const Eigen::Vector2d w = p.coupling * motors;
  j.m5 = w[0];
  j.m6 = w[1];
  return j;
}

}  // namespace rtw::calibration
