#include "hotfire/dashboard/accept_gate.h"

#include <dlfcn.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <memory>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace hotfire::dashboard {
namespace {

using AcceptFn = int (*)(int, sockaddr*, socklen_t*);

// The accept() the wrapper below stands in front of: the next definition after this program's
// (libc's, or a sanitizer's interceptor of it).
AcceptFn RealAccept() {
  static const AcceptFn real = reinterpret_cast<AcceptFn>(dlsym(RTLD_NEXT, "accept"));
  return real;
}

absl::Mutex gate_mu;
std::unique_ptr<AcceptGateOptions> gate ABSL_GUARDED_BY(gate_mu);

// Whether the gate admits `fd`, accepted from `peer`; a refused one is answered and
// closed here.
bool Judge(int fd, const sockaddr_storage& peer) {
  absl::ReaderMutexLock lock(&gate_mu);
  if (gate == nullptr) return true;
  const std::string address = AddressText(&peer);
  if (address.empty() || gate->admit(address)) return true;
  const std::string answer = gate->refusal(address);
  (void)send(fd, answer.data(), answer.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  close(fd);
  return false;
}

}  // namespace

std::string AddressText(const void* storage) {
  // As civetweb's sockaddr_to_string writes request_info.remote_addr, so that the count taken
  // here and the one released from connection_close name the same address.
  const auto* sa = static_cast<const sockaddr_storage*>(storage);
  socklen_t len = 0;
  if (sa->ss_family == AF_INET) {
    len = sizeof(sockaddr_in);
  } else if (sa->ss_family == AF_INET6) {
    len = sizeof(sockaddr_in6);
  } else {
    return "";
  }
  char text[NI_MAXHOST] = {};
  if (getnameinfo(reinterpret_cast<const sockaddr*>(sa), len, text, sizeof text, nullptr, 0, NI_NUMERICHOST) != 0) {
    return "";
  }
  return text;
}

absl::Status OpenAcceptGate(AcceptGateOptions options) {
  if (RealAccept() == nullptr) return absl::FailedPreconditionError("accept gate: the C library's accept() was not found");
  absl::MutexLock lock(&gate_mu);
  if (gate != nullptr) return absl::FailedPreconditionError("accept gate: one is open already in this process");
  gate = std::make_unique<AcceptGateOptions>(std::move(options));
  return absl::OkStatus();
}

void CloseAcceptGate() {
  absl::MutexLock lock(&gate_mu);  // waits for any Judge in progress
  gate.reset();
}

}  // namespace hotfire::dashboard

// The wrapper (see accept_gate.h). A refused connection on a non-blocking listener (civetweb's)
// reads as EAGAIN, "nothing to accept now"; on a blocking one the wrapper waits for the next.
extern "C" int accept(int listener, sockaddr* addr, socklen_t* addr_len) {
  const hotfire::dashboard::AcceptFn real = hotfire::dashboard::RealAccept();
  if (real == nullptr) {
    errno = ENOSYS;
    return -1;
  }
  for (;;) {
    sockaddr_storage peer{};
    socklen_t peer_len = sizeof peer;
    const int fd = real(listener, reinterpret_cast<sockaddr*>(&peer), &peer_len);
    if (fd < 0) return fd;
    if (hotfire::dashboard::Judge(fd, peer)) {
      if (addr != nullptr && addr_len != nullptr) {
        std::memcpy(addr, &peer, std::min<socklen_t>(*addr_len, peer_len));
        *addr_len = peer_len;
      }
      return fd;
    }
    const int flags = fcntl(listener, F_GETFL);
    if (flags >= 0 && (flags & O_NONBLOCK) != 0) {
      errno = EAGAIN;
      return -1;
    }
  }
}
