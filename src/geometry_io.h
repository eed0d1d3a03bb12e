// JSON form of SlaveGeometry (documented in docs/formats.md).
#ifndef RTW_SRC_GEOMETRY_IO_H_
#define RTW_SRC_GEOMETRY_IO_H_

#include <string>

#include <nlohmann/json.hpp>

#include "rtwin/src/geometry.h"

namespace rtw {

// One JSON object: d1, d2, d3, d4, h (m, m/rad), p_BF (3, m), R_BF (3x3,
// row-major: an array of rows), legs (3 x {A, B, stroke}), limits {m5, m6, t6}
// ([lo, hi] rad), wrist_to_tip (m).
nlohmann::json GeometryToJson(const SlaveGeometry& geometry);

// Parses and validates; `source` names the origin in error messages. Every
// field is required; unknown fields are rejected (catches typos). Throws
// std::invalid_argument naming source and field.
SlaveGeometry GeometryFromJson(const nlohmann::json& json,
                               const std::string& source);

// Reads a geometry file. Syntax errors name file, line and column.
SlaveGeometry LoadGeometry(const std::string& path);

}  // namespace rtw

#endif  // RTW_SRC_GEOMETRY_IO_H_
