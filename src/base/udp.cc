#include "rtwin/src/base/udp.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"

namespace rtw {

std::string UdpAddress::ToString() const {
  char host[INET_ADDRSTRLEN] = {0};
  inet_ntop(AF_INET, &addr.sin_addr, host, sizeof host);
  return fmt::format("{}:{}", host, ntohs(addr.sin_port));
}

bool UdpAddress::IsLoopback() const { return (ntohl(addr.sin_addr.s_addr) >> 24) == 127; }
bool UdpAddress::operator==(const UdpAddress& o) const {
  return addr.sin_addr.s_addr == o.addr.sin_addr.s_addr && addr.sin_port == o.addr.sin_port;
}

UdpAddress ParseUdpAddress(const std::string& text, const char* field, bool allow_port_zero) {
  const std::size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    throw OptionError(field, fmt::format("expected HOST:PORT, e.g. 127.0.0.1:47000 (got '{}')", text));
  }
  const std::string host = text.substr(0, colon), port_text = text.substr(colon + 1);
  if (port_text.size() > 5 || port_text.find_first_not_of("0123456789") != std::string::npos) {
    throw OptionError(field, fmt::format("port must be a number in [{}, 65535] (got '{}')",
                                         allow_port_zero ? 0 : 1, port_text));
  }
  const long port = std::stol(port_text);
  if (port > 65535 || (port == 0 && !allow_port_zero)) {
    throw OptionError(field, fmt::format("port must be in [{}, 65535] (got {})", allow_port_zero ? 0 : 1, port));
  }
  UdpAddress a;
  a.addr.sin_family = AF_INET;
  a.addr.sin_port = htons(static_cast<std::uint16_t>(port));
  const std::string h = host == "localhost" ? "127.0.0.1" : host;
  if (inet_pton(AF_INET, h.c_str(), &a.addr.sin_addr) != 1) {
    throw OptionError(field, fmt::format("'{}' is not an IPv4 address (dotted, e.g. 127.0.0.1, or localhost)", host));
  }
  return a;
}

UdpSocket::UdpSocket() {
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error(fmt::format("UDP socket: {}", std::strerror(errno)));
}

UdpSocket::UdpSocket(const UdpAddress& local) : UdpSocket() {
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&local.addr), sizeof local.addr) != 0) {
    const int e = errno;
    close(fd_);
    fd_ = -1;
    throw std::runtime_error(fmt::format("cannot listen on UDP {}: {}", local.ToString(), std::strerror(e)));
  }
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) close(fd_);
}

bool UdpSocket::Receive(char* buffer, std::size_t capacity, UdpDatagram* out) {
  sockaddr_in from{};
  socklen_t len = sizeof from;
  // MSG_TRUNC: the return value is the datagram's real size, so an oversized
  // one is told apart from one that fits exactly.
  const ssize_t n = recvfrom(fd_, buffer, capacity, MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &len);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return false;
    // An ICMP "port unreachable" of an earlier send: not this datagram's fault.
    if (errno == ECONNREFUSED) return false;
    throw std::runtime_error(fmt::format("UDP receive: {}", std::strerror(errno)));
  }
  out->size = static_cast<std::size_t>(n);
  out->truncated = out->size > capacity;
  out->from.addr = from;
  out->arrival_ns = MonotonicNs();
  return true;
}

bool UdpSocket::WaitReadable(std::int64_t timeout_ns) const {
  pollfd p{fd_, POLLIN, 0};
  const std::int64_t ns = std::max<std::int64_t>(0, timeout_ns);
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return ppoll(&p, 1, &ts, nullptr) > 0 && (p.revents & POLLIN);
}

bool UdpSocket::Send(const UdpAddress& to, std::string_view bytes) {
  const ssize_t n = sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&to.addr),
                           sizeof to.addr);
  return n == static_cast<ssize_t>(bytes.size());
}

UdpAddress UdpSocket::local_address() const {
  UdpAddress a;
  socklen_t len = sizeof a.addr;
  getsockname(fd_, reinterpret_cast<sockaddr*>(&a.addr), &len);
  return a;
}

std::int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void SleepUntilNs(std::int64_t deadline_ns, const volatile int* stop) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (stop != nullptr && *stop) return;
  }
}

}  // namespace rtw
