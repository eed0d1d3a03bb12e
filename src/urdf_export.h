// URDF of the 6-DOF serial equivalent of the millirobot (joints m1..m6 of
// docs/kinematics.md), written with urdfdom's exporter.
//
// Links: fulcrum (frame F, the root) -m1-> port_x -m2-> port_y -m3-> shaft
// -m4-> wrist_base -m5-> yaw_link -m6-> wrist_center (frame E) -fixed->
// tool_tip (frame T). All joint origins coincide at the zero configuration
// (E = F); axes and limits follow the geometry. Units: m, rad, kg, N, N m.
#ifndef RTW_SRC_URDF_EXPORT_H_
#define RTW_SRC_URDF_EXPORT_H_

#include <string>

#include "rtwin/src/geometry.h"

namespace rtw {

// The URDF document as text.
std::string MillirobotUrdf(const SlaveGeometry& geometry);

// Writes MillirobotUrdf() to `path` atomically; throws std::runtime_error.
void WriteMillirobotUrdf(const SlaveGeometry& geometry, const std::string& path);

}  // namespace rtw

#endif  // RTW_SRC_URDF_EXPORT_H_
