#include "rtwin/src/geometry.h"

#include <cstdio>
#include <fstream>
#include <string>
#include <utility>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

#include "rtwin/src/geometry_io.h"

namespace rtw {
namespace {

using testing::WriteTemp;


TEST(GeometryTest, ReferenceValuesAsSpecified) {
  const SlaveGeometry g = ReferenceGeometry();
  EXPECT_DOUBLE_EQ(g.d1, 0.30);
  EXPECT_DOUBLE_EQ(g.d4, 0.30);
  EXPECT_DOUBLE_EQ(g.h * 2 * kPi, 0.002);
  EXPECT_TRUE(g.X_BF.p.isApprox(Eigen::Vector3d(0.25, 0, 0.15)));
  for (int i = 0; i < 3; ++i) {
    // Legs 0.400 m long and splayed 35 deg from z_B, 120 deg apart.
    const Eigen::Vector3d d = g.p_BoA_B[i] - g.p_BoU_B[i];
    EXPECT_NEAR(d.norm(), 0.400, 2e-4);
    EXPECT_NEAR(std::acos(d.z() / d.norm()) * 180 / kPi, 35.0, 0.05);
  }
  EXPECT_NEAR(g.m5_limits.hi, kPi / 2, 1e-15);
  EXPECT_NEAR(g.m6_limits.width(), 1.5 * kPi, 1e-12);
  EXPECT_NEAR(g.t6_limits.width(), 4 * kPi, 1e-12);
  EXPECT_NO_THROW(ValidateGeometry(g, "reference"));
}

// The reference geometry has one source, mjcf/rtw/reference_geometry.json,
// which the MJCF generator reads too: ReferenceGeometry() is its numbers,
// bit for bit (the limit sets in deg, the screw as its lead per turn).
TEST(GeometryTest, ReferenceGeometryIsTheJsonFile) {
  std::ifstream in(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/reference_geometry.json");
  ASSERT_TRUE(in.good());
  const nlohmann::json j = nlohmann::json::parse(in);
  SlaveGeometry g = ReferenceGeometry();
  EXPECT_EQ(g.d1, j.at("d1").get<double>());
  EXPECT_EQ(g.d2, j.at("d2").get<double>());
  EXPECT_EQ(g.d3, j.at("d3").get<double>());
  EXPECT_EQ(g.d4, j.at("d4").get<double>());
  EXPECT_EQ(g.h, j.at("screw_lead").get<double>() / (2.0 * kPi));
  EXPECT_EQ(g.wrist_to_tip, j.at("wrist_to_tip").get<double>());
  EXPECT_TRUE(g.X_BF.R.isIdentity(0.0));
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(g.X_BF.p[k], j.at("p_BF").at(k).get<double>()) << k;
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(g.p_BoA_B[i][k], j.at("p_BoA_B").at(i).at(k).get<double>()) << i << k;
      EXPECT_EQ(g.p_BoU_B[i][k], j.at("p_BoU_B").at(i).at(k).get<double>()) << i << k;
    }
    EXPECT_EQ(g.stroke[k].lo, j.at("stroke").at(0).get<double>());
    EXPECT_EQ(g.stroke[k].hi, j.at("stroke").at(1).get<double>());
  }
  const double deg = kPi / 180.0;
  for (const auto& [set, name] : {std::pair{LimitSet::kAsBuilt, "as_built"},
                                  std::pair{LimitSet::kNextGeneration, "next_generation"}}) {
    ApplyLimitSet(set, &g);
    const nlohmann::json& l = j.at("limits_deg").at(name);
    for (const auto& [range, joint] : {std::pair{&g.m5_limits, "m5"}, std::pair{&g.m6_limits, "m6"},
                                       std::pair{&g.t6_limits, "t6"}}) {
      EXPECT_EQ(range->lo, l.at(joint).at(0).get<double>() * deg) << name << " " << joint;
      EXPECT_EQ(range->hi, l.at(joint).at(1).get<double>() * deg) << name << " " << joint;
    }
  }
}

TEST(GeometryTest, NextGenerationLimits) {
  SlaveGeometry g = ReferenceGeometry();
  ApplyLimitSet(LimitSet::kNextGeneration, &g);
  EXPECT_NEAR(g.m5_limits.hi * 180 / kPi, 135.0, 1e-12);
  EXPECT_NEAR(g.m6_limits.width() * 180 / kPi, 720.0, 1e-9);
  EXPECT_NEAR(g.t6_limits.width() * 180 / kPi, 1000.0, 1e-9);
}

TEST(GeometryTest, LegFrameIsARotationWithZAlongTheLeg) {
  const SlaveGeometry g = ReferenceGeometry();
  for (int i = 0; i < 3; ++i) {
    const Eigen::Matrix3d R = LegFrameRotation(g, i);
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    EXPECT_LT((R.col(2) - (g.p_BoA_B[i] - g.p_BoU_B[i]).normalized()).norm(), 1e-14);
  }
}

TEST(GeometryIoTest, JsonRoundTrip) {
  SlaveGeometry g = ReferenceGeometry();
  g.d2 = 0.2512;
  g.X_BF.R = RotZ(0.1);
  g.stroke[1] = {0.31, 0.48};
  const SlaveGeometry h = GeometryFromJson(GeometryToJson(g), "memory");
  EXPECT_DOUBLE_EQ(h.d2, 0.2512);
  EXPECT_TRUE(h.X_BF.R.isApprox(RotZ(0.1), 1e-15));
  EXPECT_DOUBLE_EQ(h.stroke[1].hi, 0.48);
  EXPECT_EQ(GeometryToJson(h), GeometryToJson(g));
}

// The base U-joint centre is "U" (not the base frame's letter); files that
// still call it "B", the thesis's name, read the same, and a leg with both is
// an error rather than a silent choice.
TEST(GeometryIoTest, LegBaseJointKeyAndItsOldName) {
  const SlaveGeometry g = ReferenceGeometry();
  nlohmann::json j = GeometryToJson(g);
  ASSERT_TRUE(j["legs"][1].contains("U"));
  EXPECT_FALSE(j["legs"][1].contains("B"));
  nlohmann::json old = j;
  for (auto& leg : old["legs"]) {
    leg["B"] = leg["U"];
    leg.erase("U");
  }
  EXPECT_EQ(GeometryToJson(GeometryFromJson(old, "old.json")), j);
  j["legs"][1]["B"] = j["legs"][1]["U"];
  RTW_EXPECT_THROWS_MESSAGE(GeometryFromJson(j, "g.json"), std::exception,
                            testing::Exactly("g.json: field 'legs[1]': has both \"U\" and its old name \"B\"; keep \"U\""));
}

TEST(GeometryIoTest, FileRoundTripAndFlatRotation) {
  nlohmann::json j = GeometryToJson(ReferenceGeometry());
  j["R_BF"] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const std::string path = WriteTemp("geometry_flat.json", j.dump());
  EXPECT_DOUBLE_EQ(LoadGeometry(path).d3, 0.15);
}

TEST(GeometryIoTest, ErrorsNameFileAndField) {
  nlohmann::json j = GeometryToJson(ReferenceGeometry());
  j.erase("d3");
  RTW_EXPECT_THROWS_MESSAGE(GeometryFromJson(j, "g.json"), std::exception,
                            testing::Exactly("g.json: field 'd3': missing"));

  j = GeometryToJson(ReferenceGeometry());
  j["legs"][1]["stroke"] = {0.5, 0.4};
  RTW_EXPECT_THROWS_MESSAGE(GeometryFromJson(j, "g.json"), std::exception,
                            testing::Exactly("g.json: field 'legs[1].stroke': empty range [0.5, 0.4]: min must be below max"));

  j = GeometryToJson(ReferenceGeometry());
  j["d_1"] = 0.3;
  RTW_EXPECT_THROWS_MESSAGE(GeometryFromJson(j, "g.json"), std::exception,
                            testing::Exactly("g.json: field 'd_1': unknown field"));

  j = GeometryToJson(ReferenceGeometry());
  j["R_BF"][0][0] = 1.1;
  RTW_EXPECT_THROWS_MESSAGE(GeometryFromJson(j, "g.json"), std::exception,
                            testing::RegexQuote("g.json: field 'R_BF': not a rotation matrix"));

  j = GeometryToJson(ReferenceGeometry());
  j["d4"] = "long";
  RTW_EXPECT_THROWS_MESSAGE(GeometryFromJson(j, "g.json"), std::exception,
                            testing::Exactly("g.json: field 'd4': expected a number, got \"long\""));

  j = GeometryToJson(ReferenceGeometry());
  j["d1"] = -0.3;
  RTW_EXPECT_THROWS_MESSAGE(GeometryFromJson(j, "g.json"), std::exception,
                            testing::Exactly("g.json: field 'd1': must be a positive length in metres, got -0.3"));
}

TEST(GeometryIoTest, SyntaxErrorNamesLineAndColumn) {
  const std::string path = WriteTemp("geometry_bad.json", "{\n  \"d1\": 0.3,\n  \"d2\": ,\n}\n");
  RTW_EXPECT_THROWS_MESSAGE(LoadGeometry(path), std::exception,
                            "^" + testing::RegexQuote(path + ":3:9: invalid JSON"));
}

TEST(GeometryIoTest, MissingFile) {
  RTW_EXPECT_THROWS_MESSAGE(LoadGeometry("/nonexistent/g.json"), std::exception,
                            testing::Exactly("/nonexistent/g.json: cannot open geometry file: No such file or directory"));
}

}  // namespace
}  // namespace rtw
