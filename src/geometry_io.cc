#include "src/geometry_io.h"

#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "src/base/json_file.h"

namespace rtw {
namespace {

using nlohmann::json;

[[noreturn]] void Fail(const std::string& source, const std::string& field,
                       const std::string& what) {
  JsonFieldError(source, field, what);
}

const json& Member(const json& obj, const char* key, const std::string& source,
                   const std::string& path) {
  return JsonMember(obj, key, source, path);
}

double Number(const json& j, const std::string& source, const std::string& field) {
  return JsonNumber(j, source, field);
}

Eigen::Vector3d Vector(const json& j, const std::string& source, const std::string& field) {
  return JsonVector3(j, source, field);
}

Range RangeOf(const json& j, const std::string& source, const std::string& field) {
  if (!j.is_array() || j.size() != 2) {
    Fail(source, field, "expected [min, max], got " + JsonPreview(j));
  }
  return {Number(j[0], source, field + "[0]"), Number(j[1], source, field + "[1]")};
}

void RejectUnknown(const json& obj, const std::set<std::string>& known,
                   const std::string& source, const std::string& path) {
  JsonRejectUnknown(obj, known, source, path);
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
  if (!j.is_object()) Fail(source, "(top level)", "expected a JSON object");
  RejectUnknown(j,
                {"units", "comment", "d1", "d2", "d3", "d4", "h", "p_BF", "R_BF",
                 "legs", "limits", "wrist_to_tip"},
                source, "");
  SlaveGeometry g;
  g.d1 = Number(Member(j, "d1", source, ""), source, "d1");
  g.d2 = Number(Member(j, "d2", source, ""), source, "d2");
  g.d3 = Number(Member(j, "d3", source, ""), source, "d3");
  g.d4 = Number(Member(j, "d4", source, ""), source, "d4");
  g.h = Number(Member(j, "h", source, ""), source, "h");
  g.X_BF.p = Vector(Member(j, "p_BF", source, ""), source, "p_BF");
  const json& R = Member(j, "R_BF", source, "");
  if (R.is_array() && R.size() == 3) {
    for (int r = 0; r < 3; ++r) {
      g.X_BF.R.row(r) =
          Vector(R[r], source, fmt::format("R_BF[{}]", r)).transpose();
    }
  } else if (R.is_array() && R.size() == 9) {
    for (int k = 0; k < 9; ++k) {
      g.X_BF.R(k / 3, k % 3) = Number(R[k], source, fmt::format("R_BF[{}]", k));
    }
  } else {
    Fail(source, "R_BF", "expected 3 rows of 3 numbers (row-major), got " + JsonPreview(R));
  }
  const json& legs = Member(j, "legs", source, "");
  if (!legs.is_array() || legs.size() != 3) {
    Fail(source, "legs", "expected an array of 3 leg objects");
  }
  for (int i = 0; i < 3; ++i) {
    const std::string path = fmt::format("legs[{}]", i);
    const json& leg = legs[i];
    if (!leg.is_object()) Fail(source, path, "expected an object");
    RejectUnknown(leg, {"A", "U", "B", "stroke"}, source, path);
    g.p_BoA_B[i] = Vector(Member(leg, "A", source, path), source, path + ".A");
    // "U" (base U-joint centre) today; "B", the thesis's letter, is
    // still read so older files keep working, but not both.
    if (leg.contains("U") && leg.contains("B")) {
      Fail(source, path, "has both \"U\" and its old name \"B\"; keep \"U\"");
    }
    const char* u_key = leg.contains("B") ? "B" : "U";
    g.p_BoU_B[i] = Vector(Member(leg, u_key, source, path), source, path + "." + u_key);
    g.stroke[i] =
        RangeOf(Member(leg, "stroke", source, path), source, path + ".stroke");
  }
  const json& limits = Member(j, "limits", source, "");
  if (!limits.is_object()) Fail(source, "limits", "expected an object");
  RejectUnknown(limits, {"m5", "m6", "t6"}, source, "limits");
  g.m5_limits = RangeOf(Member(limits, "m5", source, "limits"), source, "limits.m5");
  g.m6_limits = RangeOf(Member(limits, "m6", source, "limits"), source, "limits.m6");
  g.t6_limits = RangeOf(Member(limits, "t6", source, "limits"), source, "limits.t6");
  g.wrist_to_tip =
      Number(Member(j, "wrist_to_tip", source, ""), source, "wrist_to_tip");
  ValidateGeometry(g, source);
  return g;
}

SlaveGeometry LoadGeometry(const std::string& path) {
  return GeometryFromJson(ReadJsonFile(path, "geometry"), path);
}

}  // namespace rtw
