// A UDP socket for the real-time teleoperation link (`rtwin teleop serve`,
// the reference master; docs/teleop_serve.md): IPv4 datagrams, non-blocking,
// RAII over the file descriptor. No framing, no retries: a datagram is a
// message, and a lost one stays lost (the loop counts it).
#ifndef RTW_SRC_BASE_UDP_H_
#define RTW_SRC_BASE_UDP_H_

#include <netinet/in.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace rtw {

// An IPv4 address and port.
struct UdpAddress {
  sockaddr_in addr{};
  // "127.0.0.1:47000".
  std::string ToString() const;
  bool IsLoopback() const;
  bool operator==(const UdpAddress& o) const;
};

// Parses "HOST:PORT" (a dotted IPv4 address or "localhost"; port in [1,
// 65535], or [0, 65535] with allow_port_zero: any free port). Throws
// OptionError(field, ...) naming what is wrong.
UdpAddress ParseUdpAddress(const std::string& text, const char* field, bool allow_port_zero = false);

// What one Receive() got.
struct UdpDatagram {
  std::size_t size = 0;    // bytes of the datagram (may exceed the buffer)
  bool truncated = false;  // larger than the buffer: only its start was read
  UdpAddress from;
  std::int64_t arrival_ns = 0;  // CLOCK_MONOTONIC when it was read
};

class UdpSocket {
 public:
  // Binds to `local` (port 0: the system picks one; local_address() tells
  // which). Throws std::runtime_error with the address and errno's text.
  explicit UdpSocket(const UdpAddress& local);
  // An unbound socket for a sender (bound on its first send).
  UdpSocket();
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  // The next waiting datagram into buffer[0, capacity), without blocking:
  // false when none is waiting. Errors other than "none waiting" throw.
  bool Receive(char* buffer, std::size_t capacity, UdpDatagram* out);
  // Waits up to timeout_ns (ppoll: ns resolution) for a datagram to be
  // readable; false on timeout or a signal.
  bool WaitReadable(std::int64_t timeout_ns) const;
  // Sends one datagram; false when the kernel dropped it (buffer full, no
  // route): UDP gives no other promise.
  bool Send(const UdpAddress& to, std::string_view bytes);
  UdpAddress local_address() const;

 private:
  int fd_ = -1;
};

// CLOCK_MONOTONIC, ns.
std::int64_t MonotonicNs();
// Sleeps until CLOCK_MONOTONIC reaches deadline_ns (clock_nanosleep with
// TIMER_ABSTIME, resumed after a signal unless *stop is set).
void SleepUntilNs(std::int64_t deadline_ns, const volatile int* stop = nullptr);

}  // namespace rtw

#endif  // RTW_SRC_BASE_UDP_H_
