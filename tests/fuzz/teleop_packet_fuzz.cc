// The UDP messages of `rtwin teleop serve` and `teleop master`
// (teleop/remote.cc): ParseMasterPacket (rtwin's master message and the
// dVRK streamer's) and ParseSlaveReply. Both take bytes from the network
// and must never throw: any exception is a finding, as is a packet accepted
// with a non-finite value or an error without a detail.
#include <cmath>
#include <cstdlib>
#include <string_view>

#include "rtwin/teleop/remote.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const rtw::teleop::ParsedPacket p = rtw::teleop::ParseMasterPacket(bytes);
  if (p.ok()) {
    const rtw::teleop::MasterMessage& m = p.message;
    if (!m.position_M.allFinite() || !m.rotation_M.allFinite() || !std::isfinite(m.t_send) ||
        (m.velocity_M && !m.velocity_M->allFinite()) || (m.gripper && !std::isfinite(*m.gripper)) ||
        (m.hand_force && !m.hand_force->allFinite()) || (m.echo_t_reply && !std::isfinite(*m.echo_t_reply)) ||
        !std::isfinite(m.echo_held_s)) {
      std::abort();
    }
  } else if (p.detail.empty()) {
    std::abort();
  }
  rtw::teleop::ParseSlaveReply(bytes);
  return 0;
}
