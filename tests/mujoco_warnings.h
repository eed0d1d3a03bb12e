// The MuJoCo-warning fixture of the tests that use the twin (MuJoCo's own
// MujocoTest does the same): any MuJoCo warning raised while a test runs,
// other than a compile's (which the loaders report themselves), fails that
// test with its text, unless the test says it expects one:
//
//   TEST(SteppingLoopTest, NeverStepsPastAMujocoWarning) {
//     const rtw::testing::ExpectMujocoWarnings expected;
//     ...
//   }
//
// Registered for every test executable that links the twin
// (tests/CMakeLists.txt, tests/mujoco_warnings.cc).
#ifndef RTW_TESTS_MUJOCO_WARNINGS_H_
#define RTW_TESTS_MUJOCO_WARNINGS_H_

namespace rtw::testing {

// While one exists, MuJoCo warnings do not fail the running test.
class ExpectMujocoWarnings {
 public:
  ExpectMujocoWarnings();
  ~ExpectMujocoWarnings();
  ExpectMujocoWarnings(const ExpectMujocoWarnings&) = delete;
  ExpectMujocoWarnings& operator=(const ExpectMujocoWarnings&) = delete;
};

}  // namespace rtw::testing

#endif  // RTW_TESTS_MUJOCO_WARNINGS_H_
