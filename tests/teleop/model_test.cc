#include "teleop/model.h"

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw::teleop {
namespace {

using rtw::testing::WriteTemp;

TEST(TeleopModelTest, PhantomDefaultsAreTheSpec) {
  const Model m = PhantomModel();
  EXPECT_DOUBLE_EQ(m.slave.M, 9.641e-5);
  EXPECT_DOUBLE_EQ(m.slave.Dx, 5e-4);
  EXPECT_DOUBLE_EQ(m.master.Dx, 0.0);
  EXPECT_NEAR(std::abs(m.Ws({0.0, 2 * M_PI * 40})), 1 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(std::abs(m.Delta({0.0, 0.0})), std::pow(10, 3.8 / 20), 1e-12);
  EXPECT_NEAR(std::abs(m.b({0.0, 0.0})), 0.032 / 0.232, 1e-12);
  EXPECT_EQ(m.b.NumeratorDegree(), 18);
  EXPECT_TRUE(m.Wuh.IsProper());
  EXPECT_EQ(m.fid_samples, 16);
}

TEST(TeleopModelTest, RoundTripsThroughJson) {
  const Model m = PhantomModel();
  const std::string path = WriteTemp("teleop_model.json", ModelToJson(m).dump(1));
  const Model r = LoadModel(path);
  EXPECT_DOUBLE_EQ(r.master.K, m.master.K);
  for (double w : {0.0, 3.0, 70.0, 400.0}) {
    const std::complex<double> s(0, w);
    EXPECT_NEAR(std::abs(r.b(s) - m.b(s)), 0.0, 1e-12 * std::abs(m.b(s)));
    EXPECT_NEAR(std::abs(r.Delta(s) - m.Delta(s)), 0.0, 1e-12 * std::abs(m.Delta(s)));
    EXPECT_NEAR(std::abs(r.Wuh(s) - m.Wuh(s)), 0.0, 1e-12 * std::abs(m.Wuh(s)));
  }
}

TEST(TeleopModelTest, PartialFileKeepsDefaults) {
  const std::string path = WriteTemp("teleop_partial.json", R"({"slave": {"Dx": 0.001}, "environment": {"nominal": {"K": 0.5}}})");
  const Model r = LoadModel(path);
  EXPECT_DOUBLE_EQ(r.slave.Dx, 0.001);
  EXPECT_DOUBLE_EQ(r.slave.M, 9.641e-5);
  EXPECT_DOUBLE_EQ(r.env_nominal.K, 0.5);
  EXPECT_DOUBLE_EQ(r.env_nominal.tau, 0.05);
}

TEST(TeleopModelTest, ErrorsNameFileAndField) {
  struct Case {
    const char* json;
    const char* expect;
  };
  for (const Case& c : std::vector<Case>{
           {R"({"slave": {"Mass": 1}})", "field 'slave.Mass': unknown field"},
           {R"({"bogus": 1})", "field 'bogus': unknown field"},
           {R"({"master": {"M": -1}})", "field 'master.M': must be > 0"},
           {R"({"master": {"K": "stiff"}})", "field 'master.K': expected a number, got \"stiff\""},
           {R"({"weights": {"Ws": {"factors": [{"num": [1, 0, 0], "den": [1, 1]}]}}})", "field 'weights.Ws': improper weight"},
           {R"({"weights": {"Ws": {"factors": [{"num": [1], "den": [1, -1]}]}}})", "field 'weights.Ws.factors[0].den': has a pole"},
           {R"({"weights": {"b": {"factors": [{"num": [1], "den": [1, 1]}]}}})", "field 'weights.b': must be biproper"},
           {R"({"weights": {"Ws": {"factors": [{"num": [1], "den": [0, 0]}]}}})", "field 'weights.Ws.factors[0].den': is the zero polynomial"},
           {R"({"environment": {"fidelity_set": {"K_min": 0.6, "K_max": 0.5}}})", "field 'environment.fidelity_set.K_max': must be >= K_min"},
           {R"({"kalman": {"T": 0}})", "field 'kalman.T': must be > 0"},
           {R"({"design": {"kp_range": [1, 0.5]}})", "field 'design.kp_range': must satisfy 0 < min < max"},
           {R"({"units": "N, m, s"})", "field 'units': must be"},
           {R"({"weights": {"Ws": {"factors": [{"num": [1], "den": [1, 1], "power": 40}]}}})",
            "field 'weights.Ws.factors[0].power': 40 is out of range [1, 32]"},
           {R"({"weights": {"Ws": {"factors": [{"den": [1, 1]}]}}})", "field 'weights.Ws.factors[0].num': missing"},
           {R"({"environment": {"fidelity_set": {"samples": 0}}})",
            "field 'environment.fidelity_set.samples': 0 is out of range [1, 1000]"},
       }) {
    const std::string path = WriteTemp("teleop_bad.json", c.json);
    SCOPED_TRACE(c.json);
    RTW_EXPECT_THROWS_MESSAGE(LoadModel(path), std::exception, "^" + testing::RegexQuote(path + ": " + c.expect));
  }
  const std::string bad = WriteTemp("teleop_syntax.json", "{\n \"master\": {\"M\": }\n}");
  RTW_EXPECT_THROWS_MESSAGE(LoadModel(bad), std::exception,
                            testing::RegexQuote(bad + ":2:"));
  RTW_EXPECT_THROWS_MESSAGE(LoadModel("/nonexistent/m.json"), std::exception,
                            testing::RegexQuote("/nonexistent/m.json"));
}

}  // namespace
}  // namespace rtw::teleop
