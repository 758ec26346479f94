#include "hotfire/dashboard/accept_gate.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace hotfire::dashboard {
namespace {

sockaddr_in Loopback(const char* ip, int port) {
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, ip, &sa.sin_addr);
  return sa;
}

// A listening socket on 127.0.0.1 and clients connecting to it from chosen loopback addresses
// (any of 127/8 is loopback on Linux).
class AcceptGateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    listener_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in sa = Loopback("127.0.0.1", 0);
    ASSERT_EQ(bind(listener_, reinterpret_cast<sockaddr*>(&sa), sizeof sa), 0);
    ASSERT_EQ(listen(listener_, 16), 0);
    socklen_t len = sizeof sa;
    getsockname(listener_, reinterpret_cast<sockaddr*>(&sa), &len);
    port_ = ntohs(sa.sin_port);
  }
  void TearDown() override {
    CloseAcceptGate();
    for (int fd : fds_) close(fd);
    close(listener_);
  }
  int ConnectFrom(const char* ip) {
    const int c = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in from = Loopback(ip, 0), to = Loopback("127.0.0.1", port_);
    EXPECT_EQ(bind(c, reinterpret_cast<sockaddr*>(&from), sizeof from), 0);
    EXPECT_EQ(connect(c, reinterpret_cast<sockaddr*>(&to), sizeof to), 0);
    fds_.push_back(c);
    return c;
  }
  std::string ReadAll(int fd) {
    std::string out;
    char buf[256];
    for (ssize_t n; (n = read(fd, buf, sizeof buf)) > 0;) out.append(buf, static_cast<size_t>(n));
    return out;
  }
  static std::string PeerOf(int fd) {
    sockaddr_storage peer{};
    socklen_t len = sizeof peer;
    getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &len);
    return AddressText(&peer);
  }

  int listener_ = -1;
  int port_ = 0;
  std::vector<int> fds_;
};

TEST_F(AcceptGateTest, RefusedConnectionGetsTheAnswerAndIsClosedWhileTheNextIsAccepted) {
  std::vector<std::string> asked;
  ASSERT_TRUE(OpenAcceptGate({.admit = [&](const std::string& a) { asked.push_back(a); return a != "127.0.0.2"; },
                              .refusal = [](const std::string& a) { return "no, " + a + "\n"; }})
                  .ok());
  const int refused = ConnectFrom("127.0.0.2");
  ConnectFrom("127.0.0.3");
  sockaddr_storage peer{};
  socklen_t len = sizeof peer;
  const int fd = accept(listener_, reinterpret_cast<sockaddr*>(&peer), &len);  // blocking: skips the refused
  ASSERT_GE(fd, 0);
  fds_.push_back(fd);
  EXPECT_EQ(AddressText(&peer), "127.0.0.3");  // the caller's address buffer is filled
  EXPECT_EQ(PeerOf(fd), "127.0.0.3");
  EXPECT_EQ(asked, (std::vector<std::string>{"127.0.0.2", "127.0.0.3"}));
  EXPECT_EQ(ReadAll(refused), "no, 127.0.0.2\n");  // then end of stream: closed by the gate
}

TEST_F(AcceptGateTest, NonBlockingListenerSeesEagainForARefusedConnection) {
  std::vector<std::string> asked;
  ASSERT_TRUE(OpenAcceptGate({.admit = [&](const std::string& a) { asked.push_back(a); return false; },
                              .refusal = [](const std::string&) { return std::string(); }})
                  .ok());
  fcntl(listener_, F_SETFL, fcntl(listener_, F_GETFL) | O_NONBLOCK);
  const int refused = ConnectFrom("127.0.0.4");  // on loopback connect() returns once it is queued
  errno = 0;
  EXPECT_EQ(accept(listener_, nullptr, nullptr), -1);
  EXPECT_EQ(errno, EAGAIN);
  EXPECT_EQ(asked, std::vector<std::string>{"127.0.0.4"});  // it was judged, not merely absent
  EXPECT_EQ(ReadAll(refused), "");
}

TEST_F(AcceptGateTest, WithoutAnOpenGateEveryConnectionIsAcceptedAsBefore) {
  ASSERT_TRUE(OpenAcceptGate({.admit = [](const std::string&) { return false; },
                              .refusal = [](const std::string&) { return std::string(); }})
                  .ok());
  EXPECT_EQ(OpenAcceptGate({.admit = [](const std::string&) { return true; },
                            .refusal = [](const std::string&) { return std::string(); }})
                .code(),
            absl::StatusCode::kFailedPrecondition);  // one at a time
  CloseAcceptGate();
  ConnectFrom("127.0.0.2");
  const int fd = accept(listener_, nullptr, nullptr);
  ASSERT_GE(fd, 0);
  fds_.push_back(fd);
  EXPECT_EQ(PeerOf(fd), "127.0.0.2");
}

TEST(AddressTextTest, WritesIpv4AndIpv6AsCivetwebsRemoteAddr) {
  sockaddr_storage s{};
  auto* in6 = reinterpret_cast<sockaddr_in6*>(&s);
  in6->sin6_family = AF_INET6;
  inet_pton(AF_INET6, "::ffff:10.1.2.3", &in6->sin6_addr);
  EXPECT_EQ(AddressText(&s), "::ffff:10.1.2.3");  // getnameinfo's text, which civetweb reports
  inet_pton(AF_INET6, "fe80::1", &in6->sin6_addr);
  EXPECT_EQ(AddressText(&s), "fe80::1");
  sockaddr_storage v4{};
  auto* in = reinterpret_cast<sockaddr_in*>(&v4);
  in->sin_family = AF_INET;
  inet_pton(AF_INET, "192.168.0.9", &in->sin_addr);
  EXPECT_EQ(AddressText(&v4), "192.168.0.9");
  sockaddr_storage unix_family{};
  unix_family.ss_family = AF_UNIX;
  EXPECT_EQ(AddressText(&unix_family), "");
}

}  // namespace
}  // namespace hotfire::dashboard
