// Geometry of one RTW slave arm: every parameter of the kinematic model of
// docs/kinematics.md, with the reference (nominal) values as the default.
//
// Frames: B robot base, F fulcrum (entry port), E wrist centre, T grasper tip.
// SI units: metres and radians.
#ifndef RTW_SRC_GEOMETRY_H_
#define RTW_SRC_GEOMETRY_H_

#include <array>
#include <string>

#include "rtwin/src/se3.h"

namespace rtw {

// A closed interval [lo, hi].
struct Range {
  double lo = 0;
  double hi = 0;
  bool Contains(double x) const { return x >= lo && x <= hi; }
  double width() const { return hi - lo; }
};

// Joint-limit sets of thesis sec. 3.5.
enum class LimitSet {
  kAsBuilt,         // yaw 0..90 deg, roll 270 deg, gross rotation 720 deg
  kNextGeneration,  // yaw 0..135 deg, roll 720 deg, gross rotation 1000 deg
};

template <typename T>
struct SlaveGeometryT {
  // Tool-holding chain (m): t2/t3 axis spacing d1 (height of the holder
  // point), holder offset d2 along x, leg-side four-bar pivot height d3, and
  // d4 the distance from the holder down the shaft to the wrist centre.
  T d1, d2, d3, d4;
  T h;  // lead-screw pitch of the legs (m/rad)
  Pose<T> X_BF;  // fulcrum (port) frame F in the base B
  // Leg i (0..2): top anchor A_i on the leg side of the four-bar at the zero
  // configuration, and base U-joint centre U_i, both in B (m).
  std::array<Vec3<T>, 3> p_BoA_B;
  std::array<Vec3<T>, 3> p_BoU_B;
  // Admissible distance between the leg's U-joint centres (m).
  std::array<Range, 3> stroke;
  Range m5_limits;  // wrist yaw th_m5 (rad)
  Range m6_limits;  // wrist roll th_m6, multi-turn (rad)
  Range t6_limits;  // gross rotation th_t6, multi-turn (rad)
  T wrist_to_tip;   // wrist centre E to grasper tip T along -z_E (m)

  // The same geometry in another scalar type (jets: constant derivatives).
  template <typename U>
  SlaveGeometryT<U> Cast() const {
    SlaveGeometryT<U> g;
    g.d1 = ScalarCast<U>(d1);
    g.d2 = ScalarCast<U>(d2);
    g.d3 = ScalarCast<U>(d3);
    g.d4 = ScalarCast<U>(d4);
    g.h = ScalarCast<U>(h);
    g.X_BF = X_BF.template cast<U>();
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 3; ++k) {
        g.p_BoA_B[i][k] = ScalarCast<U>(p_BoA_B[i][k]);
        g.p_BoU_B[i][k] = ScalarCast<U>(p_BoU_B[i][k]);
      }
    }
    g.stroke = stroke;
    g.m5_limits = m5_limits;
    g.m6_limits = m6_limits;
    g.t6_limits = t6_limits;
    g.wrist_to_tip = ScalarCast<U>(wrist_to_tip);
    return g;
  }
};

using SlaveGeometry = SlaveGeometryT<double>;

// The reference geometry of docs/kinematics.md, with the as-built limits.
SlaveGeometry ReferenceGeometry();

// Sets the yaw, roll and gross-rotation limits to one of the published sets.
void ApplyLimitSet(LimitSet set, SlaveGeometry* geometry);

// Checks that the geometry is usable (finite, positive lengths, R_BF a
// rotation, non-empty ranges). Throws std::invalid_argument naming `source`
// and the offending field.
void ValidateGeometry(const SlaveGeometry& geometry, const std::string& source);

// Orientation of the frame L_i of leg i (columns x, y, z in B): z along
// A_i - U_i at the zero configuration, x = unit(z_B x z) (x_B when the leg is
// vertical), y = z x x. The U-joint and screw angles of the exact leg model are
// measured in this frame.
template <typename T>
Mat3<T> LegFrameRotation(const SlaveGeometryT<T>& g, int leg) {
  const Vec3<T> z = (g.p_BoA_B[leg] - g.p_BoU_B[leg]).normalized();
  Vec3<T> x = Vec3<T>::UnitZ().cross(z);
  if (Value(x.norm()) < 1e-9) {
    x = Vec3<T>::UnitX();
  } else {
    x.normalize();
  }
  Mat3<T> R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R;
}

}  // namespace rtw

#endif  // RTW_SRC_GEOMETRY_H_
