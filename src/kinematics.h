// Closed-form inverse and Newton forward kinematics of one RTW slave arm
// (thesis ch. 2; docs/kinematics.md restates it with clean symbols).
//
// Everything is templated on the scalar and explicitly instantiated for double
// and ceres::Jet<double, N> (N = 1, 3, 6, 7, 12) in kinematics.cc; other jet
// sizes include "src/kinematics_impl.h". Calibration differentiates exactly the
// code replay runs.
//
// Derivatives (jets) are exact wherever the solution is an isolated smooth
// function of its inputs. They do not exist, and jets carry no meaningful
// derivative, at:
//   - the yaw singularity th_m5 = 0 (roll and gross rotation align: only
//     th_t6 - th_m6 is defined) and th_m5 = pi;
//   - the wrist at the port (th_m4 = 0);
//   - tangent cases of the subproblems where two branches merge (the four-bar
//     fully stretched, the holder U-joint at +-pi/2);
//   - a singular leg Jacobian in the forward kinematics.
// The FK's Newton iterations run in double; jets get their derivatives from
// the implicit function theorem (one Newton step in the jet type at the
// converged solution), which is exact to first order.
#ifndef RTW_SRC_KINEMATICS_H_
#define RTW_SRC_KINEMATICS_H_

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "rtwin/src/geometry.h"
#include "rtwin/src/se3.h"

namespace rtw {

// Outcome of a kinematics call. Expected outcomes are data, not exceptions.
enum class Status {
  kOk,
  kInvalidInput,      // non-finite input
  kWristAtPort,       // insertion th_m4 = 0: the shaft direction is undefined
  kOutOfReach,        // a subproblem has no solution (pose not reachable)
  kBranchOutOfRange,  // no solution branch in the mechanical range
  kLegStrokeExceeded,
  kYawOutOfRange,
  kRollOutOfRange,
  kGrossRotationOutOfRange,
  kNoConvergence,     // FK Newton did not converge
  kSingular,          // FK leg Jacobian singular
};

// Lower-case word used in files and on the command line ("ok",
// "out_of_reach", ...).
const char* StatusWord(Status status);
// The inverse of StatusWord; nullopt for an unknown word.
std::optional<Status> StatusFromWord(const std::string& word);
// Whether an IK that ended with `status` computed every joint (only a limit
// is violated, or none).
constexpr bool JointsComputed(Status status) {
  return status == Status::kOk || status == Status::kLegStrokeExceeded ||
         status == Status::kYawOutOfRange || status == Status::kRollOutOfRange ||
         status == Status::kGrossRotationOutOfRange;
}

// Leg-length model.
enum class LegModel {
  kApproximate,  // l_i = distance between the leg's U-joint centres (h ignored)
  kExact,        // l_i = extension of the prismatic joint: distance - h th_l4
};

// All joints of one arm.
template <typename T>
struct SlaveJoints {
  std::array<T, 3> l{};     // leg lengths l1..l3 (m), see LegModel
  std::array<T, 6> t{};     // tool-holding chain th_t1..th_t6 (rad)
  T m4{};                   // insertion: port to wrist centre (m)
  T m5{};                   // wrist yaw th_m5 (rad), mechanically in [0, pi]
  T m6{};                   // wrist roll th_m6 (rad)
  std::array<T, 3> m123{};  // port ball joint th_m1..th_m3 of the 6-DOF
                            // serial equivalent (rad); IK fills it only with
                            // IkOptions::port_angles
};

// Per-leg solution: the U-joint and screw angles of the exact model, measured
// in the leg frame L_i (LegFrameRotation).
template <typename T>
struct LegSolution {
  T length{};    // l_i in the requested LegModel (m)
  T distance{};  // distance between the U-joint centres (m)
  T th_l1{}, th_l2{};  // base U-joint (rad); exact model only
  T th_l4{};           // lead-screw nut rotation (rad); exact model only
  T th_l5{};           // top U-joint first axis (rad); exact model only
  bool ok = true;      // false when the exact model's subproblems fail
};

// Which solution of each subproblem to take: -1 picks the mechanically
// feasible one (yaw in [0, pi], gross-stage angles in [-pi/2, pi/2]); 0 or 1
// forces that index (see EnumerateIk).
struct IkBranch {
  int millirobot = -1;  // SP2 for (th_m6, th_m5)
  int t3 = -1;          // SP3 for th_t3
  int t12 = -1;         // SP2 for (th_t1, th_t2)
  int t45 = -1;         // SP2 for (th_t4, th_t5)
};

struct IkOptions {
  LegModel legs = LegModel::kApproximate;
  // Report yaw, roll, gross rotation and leg stroke outside their limits.
  bool check_limits = true;
  // At the yaw singularity, split th_t6 - th_m6 continuously with this
  // previous solution (nullptr: th_m6 = 0).
  const SlaveJoints<double>* previous = nullptr;
  IkBranch branch;
  // Also fill SlaveJoints::m123 (the serial-equivalent port angles; not
  // needed by the robot's own joints, so off by default).
  bool port_angles = false;
};

template <typename T>
struct IkSolution {
  Status status = Status::kOk;
  SlaveJoints<T> q;            // filled as far as the solve got
  bool yaw_singular = false;   // th_m5 = 0: only th_t6 - th_m6 is defined
  std::array<LegSolution<T>, 3> legs{};
  IkBranch branch;             // the indices actually taken
};

// Millirobot (serial part inside the body) from X_FE.
template <typename T>
struct MillirobotSolution {
  Status status = Status::kOk;
  T m4{}, m5{}, m6{};
  std::array<T, 3> m123{};
  Pose<T> X_FShaft;  // frame Shaft at the wrist centre, aligned with the shaft, in F
  bool yaw_singular = false;
  int count = 0;  // number of SP2 solutions (0, 1 or 2)
};

// Inverse kinematics of the millirobot: insertion, yaw and roll (th_m6 in
// (-pi, pi]) and, with port_angles, th_m1..th_m3 of the serial equivalent.
// `branch` as in IkBranch.
template <typename T>
MillirobotSolution<T> SolveMillirobotIk(const Pose<T>& X_FE, int branch = -1,
                                        bool port_angles = true);

// Forward kinematics of the 6-DOF serial equivalent m1..m6 (X_FE).
template <typename T>
Pose<T> MillirobotFk(const std::array<T, 3>& m123, const T& m4, const T& m5,
                     const T& m6);

// Leg solutions for the gross-stage angles (th_t1, th_t2, th_t3).
template <typename T>
std::array<LegSolution<T>, 3> SolveLegs(const SlaveGeometryT<T>& geometry,
                                        const std::array<T, 3>& t123,
                                        LegModel model);

// Full inverse kinematics: millirobot, tool-holding chain, legs. Angles
// th_t6 and th_m6 are principal values in (-pi, pi] (unwrap them with
// continuity.h for trajectories).
template <typename T>
IkSolution<T> SolveIk(const SlaveGeometryT<T>& geometry, const Pose<T>& X_FE,
                      const IkOptions& options = {});

// Every solution branch (up to 16), each with its status; the mechanically
// feasible one is the one SolveIk returns by default.
template <typename T>
std::vector<IkSolution<T>> EnumerateIk(const SlaveGeometryT<T>& geometry,
                                       const Pose<T>& X_FE,
                                       IkOptions options = {});

struct FkOptions {
  LegModel legs = LegModel::kApproximate;
  int max_iterations = 50;
  double tolerance = 1e-13;  // on the leg-length residual (m)
  // Previous (th_t1, th_t2, th_t3) to start Newton from; zero configuration
  // when empty (cold start).
  std::optional<std::array<double, 3>> warm_start;
  // Report leg stroke, yaw, roll and gross rotation outside their limits.
  bool check_limits = true;
};

template <typename T>
struct FkSolution {
  Status status = Status::kOk;
  Pose<T> X_FE;
  SlaveJoints<T> q;
  int iterations = 0;
  double residual = 0;  // max |leg-length residual| at the end (m)
};

// Forward kinematics from the actuated joints: Newton on the three leg
// equations, the fulcrum constraint in closed form, then X_FE.
template <typename T>
FkSolution<T> SolveFk(const SlaveGeometryT<T>& geometry,
                      const std::array<T, 3>& l, const T& t6, const T& m5,
                      const T& m6, const FkOptions& options = {});

// X_FE of the open chain t1..t6, m5, m6 (no constraints applied).
template <typename T>
Pose<T> ChainFk(const SlaveGeometryT<T>& geometry, const std::array<T, 6>& t,
                const T& m5, const T& m6);

// Pose of the grasper tip T in F.
template <typename T>
Pose<T> TipPose(const SlaveGeometryT<T>& geometry, const Pose<T>& X_FE) {
  return X_FE * Pose<T>::Translation(Vec3<T>(T(0), T(0), -geometry.wrist_to_tip));
}

// Jacobian d(leg distance)/d(th_t1, th_t2, th_t3) in the approximate model,
// analytic (rows: legs).
Eigen::Matrix3d LegDistanceJacobian(const SlaveGeometry& geometry,
                                    const std::array<double, 3>& t123);

}  // namespace rtw

#endif  // RTW_SRC_KINEMATICS_H_
