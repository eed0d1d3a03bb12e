#include "rtwin/src/geometry_io.h"

#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/json_file.h"

namespace rtw {
namespace {

using nlohmann::json;

Range RangeOf(const json& j, const std::string& source, const std::string& field) {
  if (!j.is_array() || j.size() != 2) {
    JsonFieldError(source, field, "expected [min, max], got " + JsonPreview(j));
  }
  return {JsonNumber(j[0], source, field + "[0]"), JsonNumber(j[1], source, field + "[1]")};
}

json ToJson(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json ToJson(const Range& r) { return json::array({r.lo, r.hi}); }

}  // namespace

json GeometryToJson(const SlaveGeometry& g) {
  json out;
  out["units"] = "SI: lengths m, angles rad, pitch m/rad";
  out["d1"] = g.d1;
  out["d2"] = g.d2;
  out["d3"] = g.d3;
  out["d4"] = g.d4;
  out["h"] = g.h;
  out["p_BF"] = ToJson(g.X_BF.p);
  json R = json::array();
  for (int r = 0; r < 3; ++r) {
    R.push_back(json::array({g.X_BF.R(r, 0), g.X_BF.R(r, 1), g.X_BF.R(r, 2)}));
  }
  out["R_BF"] = R;
  json legs = json::array();
  for (int i = 0; i < 3; ++i) {
    legs.push_back({{"A", ToJson(g.p_BoA_B[i])},
                    {"U", ToJson(g.p_BoU_B[i])},
                    {"stroke", ToJson(g.stroke[i])}});
  }
  out["legs"] = legs;
  out["limits"] = {{"m5", ToJson(g.m5_limits)},
                   {"m6", ToJson(g.m6_limits)},
                   {"t6", ToJson(g.t6_limits)}};
  out["wrist_to_tip"] = g.wrist_to_tip;
  return out;
}

SlaveGeometry GeometryFromJson(const json& j, const std::string& source) {
  if (!j.is_object()) JsonFieldError(source, "(top level)", "expected a JSON object");
  JsonRejectUnknown(j,
                {"units", "comment", "d1", "d2", "d3", "d4", "h", "p_BF", "R_BF",
                 "legs", "limits", "wrist_to_tip"},
                source, "");
  SlaveGeometry g;
  g.d1 = JsonNumber(JsonMember(j, "d1", source, ""), source, "d1");
  g.d2 = JsonNumber(JsonMember(j, "d2", source, ""), source, "d2");
  g.d3 = JsonNumber(JsonMember(j, "d3", source, ""), source, "d3");
  g.d4 = JsonNumber(JsonMember(j, "d4", source, ""), source, "d4");
  g.h = JsonNumber(JsonMember(j, "h", source, ""), source, "h");
  g.X_BF.p = JsonVector3(JsonMember(j, "p_BF", source, ""), source, "p_BF");
  const json& R = JsonMember(j, "R_BF", source, "");
  if (R.is_array() && R.size() == 3) {
    for (int r = 0; r < 3; ++r) {
      g.X_BF.R.row(r) =
          JsonVector3(R[r], source, fmt::format("R_BF[{}]", r)).transpose();
    }
  } else if (R.is_array() && R.size() == 9) {
    for (int k = 0; k < 9; ++k) {
      g.X_BF.R(k / 3, k % 3) = JsonNumber(R[k], source, fmt::format("R_BF[{}]", k));
    }
  } else {
    JsonFieldError(source, "R_BF", "expected 3 rows of 3 numbers (row-major), got " + JsonPreview(R));
  }
  const json& legs = JsonMember(j, "legs", source, "");
  if (!legs.is_array() || legs.size() != 3) {
    JsonFieldError(source, "legs", "expected an array of 3 leg objects");
  }
  for (int i = 0; i < 3; ++i) {
    const std::string path = fmt::format("legs[{}]", i);
    const json& leg = legs[i];
    if (!leg.is_object()) JsonFieldError(source, path, "expected an object");
    JsonRejectUnknown(leg, {"A", "U", "B", "stroke"}, source, path);
    g.p_BoA_B[i] = JsonVector3(JsonMember(leg, "A", source, path), source, path + ".A");
    // "U" (base U-joint centre) today; "B", the thesis's letter, is
    // still read so older files keep working, but not both.
    if (leg.contains("U") && leg.contains("B")) {
      JsonFieldError(source, path, "has both \"U\" and its old name \"B\"; keep \"U\"");
    }
    const char* u_key = leg.contains("B") ? "B" : "U";
    g.p_BoU_B[i] = JsonVector3(JsonMember(leg, u_key, source, path), source, path + "." + u_key);
    g.stroke[i] =
        RangeOf(JsonMember(leg, "stroke", source, path), source, path + ".stroke");
  }
  const json& limits = JsonMember(j, "limits", source, "");
  if (!limits.is_object()) JsonFieldError(source, "limits", "expected an object");
  JsonRejectUnknown(limits, {"m5", "m6", "t6"}, source, "limits");
  g.m5_limits = RangeOf(JsonMember(limits, "m5", source, "limits"), source, "limits.m5");
  g.m6_limits = RangeOf(JsonMember(limits, "m6", source, "limits"), source, "limits.m6");
  g.t6_limits = RangeOf(JsonMember(limits, "t6", source, "limits"), source, "limits.t6");
  g.wrist_to_tip =
      JsonNumber(JsonMember(j, "wrist_to_tip", source, ""), source, "wrist_to_tip");
  ValidateGeometry(g, source);
  return g;
}

SlaveGeometry LoadGeometry(const std::string& path) {
  return GeometryFromJson(ReadJsonFile(path, "geometry"), path);
}

}  // namespace rtw
