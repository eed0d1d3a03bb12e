#include "rtwin/teleop/model.h"

#include <functional>

#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "tests/test_support.h"

namespace rtw::teleop {
namespace {

using rtw::testing::WriteTemp;

TEST(TeleopModelTest, PhantomDefaultsAreTheSpec) {
  const Model m = PhantomModel();
  // SI: kg, N s/m (the thesis's 9.641e-5 N s^2/mm, 5e-4 N s/mm).
  EXPECT_DOUBLE_EQ(m.slave.M, 0.09641);
  EXPECT_DOUBLE_EQ(m.slave.Dx, 0.5);
  EXPECT_DOUBLE_EQ(m.env_nominal.K, 350.0);
  EXPECT_DOUBLE_EQ(m.hop_nominal.K, 1510.0);
  EXPECT_DOUBLE_EQ(m.kalman.d_pos, 3e-5);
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

TEST(TeleopModelTest, ForceSensorDelayIsSecondsInBothUnitSystems) {
  for (const char* units : {"SI", "N, mm, s"}) {
    const std::string path = WriteTemp("teleop_sensor.json", std::string(R"({"units": ")") + units +
                                                                 R"(", "force_sensor": {"delay": 0.006, "pade_order": 3}})");
    const Model r = LoadModel(path);
    EXPECT_EQ(r.force_sensor_delay, 0.006) << units;
    EXPECT_EQ(r.force_sensor_pade_order, 3) << units;
    const Model back = ModelFromJson(ModelToJson(r), "round trip");
    EXPECT_EQ(back.force_sensor_delay, 0.006);
    EXPECT_EQ(back.force_sensor_pade_order, 3);
  }
  EXPECT_EQ(PhantomModel().force_sensor_delay, 0.0);  // the spec's ideal sensor
}

TEST(TeleopModelTest, PartialFileKeepsDefaults) {
  const std::string path =
      WriteTemp("teleop_partial.json", R"({"units": "SI", "slave": {"Dx": 1.0}, "environment": {"nominal": {"K": 500}}})");
  const Model r = LoadModel(path);
  EXPECT_DOUBLE_EQ(r.slave.Dx, 1.0);
  EXPECT_DOUBLE_EQ(r.slave.M, 0.09641);
  EXPECT_DOUBLE_EQ(r.env_nominal.K, 500.0);
  EXPECT_DOUBLE_EQ(r.env_nominal.tau, 0.05);
}

// A file of the first format version (no "units": the thesis's N, mm, s) is
// converted to SI on load; missing fields keep the Phantom defaults.
TEST(TeleopModelTest, FileWithoutUnitsIsTheThesisScale) {
  const std::string path = WriteTemp("teleop_partial_mm.json", R"({"slave": {"Dx": 0.001}, "environment": {"nominal": {"K": 0.5}}})");
  const Model r = LoadModel(path);
  EXPECT_NEAR(r.slave.Dx, 1.0, 1e-12);          // 0.001 N s/mm
  EXPECT_NEAR(r.env_nominal.K, 500.0, 1e-12);   // 0.5 N/mm
  EXPECT_NEAR(r.slave.M, 0.09641, 1e-15);       // the default, through the thesis's scale and back
  EXPECT_DOUBLE_EQ(r.env_nominal.tau, 0.05);
}

// An old "N, mm, s" model file and its SI equivalent load to the same model.
TEST(TeleopModelTest, ThesisUnitsFileEqualsItsSiEquivalent) {
  const std::string weights =
      R"("weights": {"Ws": {"gain": 2, "factors": [{"num": [1], "den": [0.01, 1]}]}})";
  const std::string mm = std::string(R"({"units": "N, mm, s", "name": "x",
      "master": {"M": 1e-4, "B": 0.003, "K": 0.04},
      "slave": {"M": 2e-4, "B": 0.002, "K": 0.03, "Dx": 6e-4},
      "environment": {"nominal": {"K": 0.4, "tau": 0.04},
                      "fidelity_set": {"K_min": 0.1, "K_max": 0.6, "tau": 0.03, "samples": 5},
                      "stability_set": {"tau_max": 0.06, "K_check_min": 0.002, "K_check_max": 2000}},
      "operator": {"nominal": {"K": 1.2, "tau": 0.02}, "stability_set": {"K_min": 0.3, "K_max": 3}},
      "kalman": {"T": 0.002, "d_pos": 0.02, "rho": 20, "d_acc": 10, "d_F": 0.03},
      "design": {"kp_range": [0.02, 5], "kd_range": [0.0002, 0.05], "kf_range": [0.1, 3]},
      )") + weights + "}";
  const std::string si = std::string(R"({"units": "SI", "name": "x",
      "master": {"M": 0.1, "B": 3, "K": 40},
      "slave": {"M": 0.2, "B": 2, "K": 30, "Dx": 0.6},
      "environment": {"nominal": {"K": 400, "tau": 0.04},
                      "fidelity_set": {"K_min": 100, "K_max": 600, "tau": 0.03, "samples": 5},
                      "stability_set": {"tau_max": 0.06, "K_check_min": 2, "K_check_max": 2e6}},
      "operator": {"nominal": {"K": 1200, "tau": 0.02}, "stability_set": {"K_min": 300, "K_max": 3000}},
      "kalman": {"T": 0.002, "d_pos": 2e-5, "rho": 0.02, "d_acc": 0.01, "d_F": 0.03},
      "design": {"kp_range": [20, 5000], "kd_range": [0.2, 50], "kf_range": [0.1, 3]},
      )") + weights + "}";
  const Model a = LoadModel(WriteTemp("teleop_mm.json", mm));
  const Model b = LoadModel(WriteTemp("teleop_si.json", si));
  const nlohmann::json ja = ModelToJson(a), jb = ModelToJson(b);
  // Every number of the two models agrees to rounding.
  std::function<void(const nlohmann::json&, const nlohmann::json&, const std::string&)> same =
      [&](const nlohmann::json& x, const nlohmann::json& y, const std::string& at) {
        ASSERT_EQ(x.type(), y.type()) << at;
        if (x.is_number()) {
          EXPECT_NEAR(x.get<double>(), y.get<double>(), 1e-12 * std::abs(y.get<double>())) << at;
        } else if (x.is_structured()) {
          ASSERT_EQ(x.size(), y.size()) << at;
          for (auto it = y.begin(); it != y.end(); ++it) {
            const std::string key = y.is_object() ? it.key() : std::to_string(std::distance(y.begin(), it));
            same(y.is_object() ? x.at(it.key()) : x.at(std::distance(y.begin(), it)), *it, at + "/" + key);
          }
        } else {
          EXPECT_EQ(x, y) << at;
        }
      };
  same(ja, jb, "");
  EXPECT_EQ(ja["units"], "SI");
  EXPECT_NEAR(a.slave.Dx, 0.6, 1e-15);
  EXPECT_NEAR(a.kalman.d_pos, 2e-5, 1e-20);
  EXPECT_NEAR(a.kp_max, 5000.0, 1e-9);
  // The Phantom model written as an N, mm, s file reads back as itself.
  const Model p = PhantomModel();
  nlohmann::json old = ModelToJson(p);
  old["units"] = "N, mm, s";
  for (const char* side : {"master", "slave"}) {
    for (auto& [k, v] : old[side].items()) v = v.get<double>() / 1e3;
  }
  old["environment"]["nominal"]["K"] = 0.35;
  old["operator"]["nominal"]["K"] = 1.51;
  old["environment"]["fidelity_set"]["K_min"] = 0.2;
  old["environment"]["fidelity_set"]["K_max"] = 0.5;
  old["environment"]["stability_set"]["K_check_min"] = 1e-3;
  old["environment"]["stability_set"]["K_check_max"] = 1e3;
  old["operator"]["stability_set"] = {{"K_min", 0.2}, {"K_max", 2.0}};
  old["kalman"]["d_pos"] = 0.03;
  old["kalman"]["rho"] = 24.06;
  old["kalman"]["d_acc"] = 11.98;
  old["design"]["kp_range"] = {0.01, 10.0};
  old["design"]["kd_range"] = {1e-4, 0.1};
  same(ModelToJson(ModelFromJson(old, "old")), ModelToJson(p), "");
  // A unit system other than these two is an error naming the field.
  RTW_EXPECT_THROWS_MESSAGE(ModelFromJson(nlohmann::json{{"units", "mm"}}, "f.json"), InputError,
                            "f.json: field 'units': must be \"SI\" or \"N, mm, s\"");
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
           // In range number by number, singular to the design's numerics.
           {R"({"weights": {"Ws": {"factors": [{"num": [1], "den": [1e30, 1], "power": 20}]}}})",
            "field 'weights.Ws.factors[0].den': has a pole at 1e-30 rad/s"},
           {R"({"weights": {"b": {"factors": [{"num": [1e-30, 1], "den": [1, 1]}]}}})",
            "field 'weights.b.factors[0].num': has a zero at 1e+30 rad/s"},
           {R"({"weights": {"Ws": {"gain": 1e300, "factors": [{"num": [1], "den": [1, 1]}]}}})",
            "field 'weights.Ws': the peak of |W(jw)| over [0.0001, 1e+08] rad/s must be in [1e-12, 1e+12] (got 1e+300"},
           {R"({"environment": {"fidelity_set": {"K_min": 0.6, "K_max": 0.5}}})", "field 'environment.fidelity_set.K_max': must be >= K_min"},
           {R"({"kalman": {"T": 0}})", "field 'kalman.T': must be > 0"},
           {R"({"design": {"kp_range": [1, 0.5]}})", "field 'design.kp_range': must satisfy 0 < min < max"},
           {R"({"units": "N, m, s"})", "field 'units': must be"},
           {R"({"weights": {"Ws": {"factors": [{"num": [1], "den": [1, 1], "power": 40}]}}})",
            "field 'weights.Ws.factors[0].power': 40 is out of range [1, 32]"},
           {R"({"weights": {"Ws": {"factors": [{"den": [1, 1]}]}}})", "field 'weights.Ws.factors[0].num': missing"},
           {R"({"weights": {"Ws": {"factors": [{"num": [1], "den": [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]}]}}})",
            "field 'weights.Ws.factors[0].den': at most 65 coefficients, degree 64 (got 66)"},
           {R"({"weights": {"Ws": {"factors": [{"num": [1], "den": [1, 1, 1], "power": 20}, {"num": [1], "den": [1, 1], "power": 32}]}}})",
            "field 'weights.Ws.factors[1]': the weight's order (sum of power x degree of its factors) must be at most 64 (got 72"},
           {R"({"environment": {"fidelity_set": {"samples": 0}}})",
            "field 'environment.fidelity_set.samples': 0 is out of range [1, 1000]"},
           {R"({"force_sensor": {"delay": -0.001}})", "field 'force_sensor.delay': must be >= 0"},
           {R"({"force_sensor": {"pade_order": 2.5}})", "field 'force_sensor.pade_order': must be an integer in [1, 8]"},
           {R"({"force_sensor": {"lag": 1}})", "field 'force_sensor.lag': unknown field"},
       }) {
    const std::string path = WriteTemp("teleop_bad.json", c.json);
    SCOPED_TRACE(c.json);
    RTW_EXPECT_THROWS_MESSAGE(LoadModel(path), std::exception, "^" + testing::RegexQuote(path + ": " + c.expect));
  }
  // A zero at s = 0 (a differentiator) is a weight's, not out of the band.
  EXPECT_NO_THROW(LoadModel(WriteTemp("teleop_zero_at_0.json",
                                      R"({"weights": {"Wuh": {"factors": [{"num": [1, 0], "den": [1, 1]}]}}})")));
  const std::string bad = WriteTemp("teleop_syntax.json", "{\n \"master\": {\"M\": }\n}");
  RTW_EXPECT_THROWS_MESSAGE(LoadModel(bad), std::exception,
                            testing::RegexQuote(bad + ":2:"));
  RTW_EXPECT_THROWS_MESSAGE(LoadModel("/nonexistent/m.json"), std::exception,
                            testing::RegexQuote("/nonexistent/m.json"));
}

// Every field has a physical range, checked on load (SI, also for a file in
// the thesis's units): values that overflow the numerics never reach them.
TEST(TeleopModelTest, FieldsOutsideTheirRangesAreRefused) {
  const std::pair<std::string, std::string> cases[] = {
      {R"({"units":"SI","kalman":{"T":1e-300}})", "field 'kalman.T': must be in [1e-05, 0.1] s (got 1e-300)"},
      {R"({"units":"SI","kalman":{"rho":1e300}})", "field 'kalman.rho': must be in [0, 1000] m/s^2 sqrt(s)"},
      {R"({"units":"SI","master":{"M":1e-300}})", "field 'master.M': must be in [1e-06, 100] kg (got 1e-300)"},
      {R"({"units":"SI","slave":{"K":1e30}})", "field 'slave.K': must be in [0, 1e+07] N/m"},
      {R"({"units":"SI","environment":{"nominal":{"tau":100}}})", "field 'environment.nominal.tau': must be in [0, 10] s"},
      {R"({"units":"SI","force_sensor":{"delay":1}})", "field 'force_sensor.delay': must be in [0, 0.05] s (got 1)"},
      {R"({"units":"N, mm, s","master":{"M":1e-12}})",
       "field 'master.M': must be in [1e-06, 100] kg (got 1e-09 after conversion to SI)"},
  };
  for (const auto& [text, message] : cases) {
    const std::string path = WriteTemp("teleop_model_range.json", text);
    RTW_EXPECT_THROWS_MESSAGE(LoadModel(path), InputError, testing::RegexQuote(path + ": " + message));
  }
}

}  // namespace
}  // namespace rtw::teleop
