#include "tests/mujoco_warnings.h"

#include <atomic>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rtwin/twin/model.h"

namespace rtw::testing {
namespace {

std::mutex g_mutex;
std::vector<std::string> g_messages;  // the running test's unexpected warnings
std::atomic<int> g_expected{0};       // ExpectMujocoWarnings alive

void RecordWarning(const char* message) {
  if (g_expected.load() > 0) return;
  const std::lock_guard<std::mutex> lock(g_mutex);
  g_messages.emplace_back(message);
}

class MujocoWarningListener : public ::testing::EmptyTestEventListener {
  void OnTestStart(const ::testing::TestInfo&) override {
    const std::lock_guard<std::mutex> lock(g_mutex);
    g_messages.clear();
  }
  void OnTestEnd(const ::testing::TestInfo&) override {
    std::vector<std::string> messages;
    {
      const std::lock_guard<std::mutex> lock(g_mutex);
      messages.swap(g_messages);
    }
    for (const std::string& m : messages) ADD_FAILURE() << "unexpected MuJoCo warning: " << m;
  }
};

// Registered before main: the hook, and the listener (gtest owns it).
const bool kRegistered = [] {
  twin::SetWarningTextHook(&RecordWarning);
  ::testing::UnitTest::GetInstance()->listeners().Append(new MujocoWarningListener);
  return true;
}();

}  // namespace

ExpectMujocoWarnings::ExpectMujocoWarnings() { g_expected.fetch_add(1); }
ExpectMujocoWarnings::~ExpectMujocoWarnings() { g_expected.fetch_sub(1); }

}  // namespace rtw::testing
