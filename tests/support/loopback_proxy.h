// LoopbackProxy: a TCP proxy on a free 127.0.0.1 port to 127.0.0.1:<upstream_port>, for tests
// that break a gRPC connection at a chosen point (a pulled cable with a reset). It accepts,
// connects upstream, and pumps both directions on a thread per connection; what to forward and
// when to cut is the test's: a Relay per connection sees every chunk read and answers how many
// of its bytes to forward and whether to cut (shut both sockets down) after them. Connections
// are numbered from 0 in the order accepted. The destructor stops and joins everything.
#ifndef HOTFIRE_TESTS_SUPPORT_LOOPBACK_PROXY_H_
#define HOTFIRE_TESTS_SUPPORT_LOOPBACK_PROXY_H_

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace hotfire::testing {

class LoopbackProxy {
 public:
  struct Verdict {
    size_t forward = 0;  // the first `forward` bytes of the chunk go on
    bool cut = false;    // then the connection is cut
  };
  // One connection's policy. Called from its pump thread only.
  class Relay {
   public:
    virtual ~Relay() = default;
    // `n` bytes just read, from the server (towards the client) or from the client.
    virtual Verdict OnBytes(bool from_server, const unsigned char* data, size_t n) = 0;
  };
  using RelayFactory = std::function<std::unique_ptr<Relay>(size_t connection)>;

  LoopbackProxy(int upstream_port, RelayFactory relays) : upstream_port_(upstream_port), relays_(std::move(relays)) {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    const int one = 1;
    ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
    ::listen(listen_fd_, 16);
    socklen_t len = sizeof addr;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    accept_thread_ = std::thread([this] { AcceptLoop(); });
  }
  ~LoopbackProxy() {
    stop_ = true;
    ::shutdown(listen_fd_, SHUT_RDWR);
    ::close(listen_fd_);
    accept_thread_.join();
    std::lock_guard<std::mutex> lock(mu_);
    for (std::thread& t : pumps_) t.join();
  }
  LoopbackProxy(const LoopbackProxy&) = delete;
  LoopbackProxy& operator=(const LoopbackProxy&) = delete;

  int port() const { return port_; }
  // Connections cut by a Relay's verdict so far.
  int cuts() const { return cuts_.load(); }

 private:
  void AcceptLoop() {
    while (!stop_) {
      const int client = ::accept(listen_fd_, nullptr, nullptr);
      if (client < 0) return;
      const int server = ::socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in addr{};
      addr.sin_family = AF_INET;
      addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      addr.sin_port = htons(static_cast<uint16_t>(upstream_port_));
      if (::connect(server, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
        ::close(client);
        ::close(server);
        continue;
      }
      std::lock_guard<std::mutex> lock(mu_);
      std::shared_ptr<Relay> relay = relays_(connections_++);
      pumps_.emplace_back([this, client, server, relay] { Pump(client, server, relay.get()); });
    }
  }

  static bool SendAll(int fd, const unsigned char* data, size_t n) {
    while (n > 0) {
      const ssize_t sent = ::send(fd, data, n, MSG_NOSIGNAL);
      if (sent <= 0) return false;
      data += sent;
      n -= static_cast<size_t>(sent);
    }
    return true;
  }

  void Pump(int client, int server, Relay* relay) {
    unsigned char buffer[65536];
    pollfd fds[2] = {{client, POLLIN, 0}, {server, POLLIN, 0}};
    bool done = false;
    while (!done && !stop_) {
      if (::poll(fds, 2, 100) < 0) break;
      for (int side = 0; side < 2 && !done; ++side) {  // 0: from the client, 1: from the server
        if ((fds[side].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
        const ssize_t got = ::read(fds[side].fd, buffer, sizeof buffer);
        if (got <= 0) {
          done = true;
          break;
        }
        const Verdict verdict = relay->OnBytes(side == 1, buffer, static_cast<size_t>(got));
        const size_t forward = verdict.forward < static_cast<size_t>(got) ? verdict.forward : static_cast<size_t>(got);
        if (forward > 0 && !SendAll(side == 0 ? server : client, buffer, forward)) done = true;
        if (verdict.cut) {
          ++cuts_;
          done = true;
        }
      }
    }
    ::shutdown(client, SHUT_RDWR);
    ::shutdown(server, SHUT_RDWR);
    ::close(client);
    ::close(server);
  }

  const int upstream_port_;
  const RelayFactory relays_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> cuts_{0};
  std::thread accept_thread_;
  std::mutex mu_;
  size_t connections_ = 0;
  std::vector<std::thread> pumps_;
};

}  // namespace hotfire::testing

#endif  // HOTFIRE_TESTS_SUPPORT_LOOPBACK_PROXY_H_
