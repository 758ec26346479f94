// HttpGet: one HTTP/1.0 GET to 127.0.0.1:<port> over a plain socket, for the metrics tests (the
// /metrics page, Prometheus' query API). Returns the body of a 200 answer; other statuses and
// socket errors as an error naming the URL. No keep-alive, no chunking (HTTP/1.0 answers end
// at the close). Blocking, with a receive timeout; not for production.
#ifndef HOTFIRE_TESTS_METRICS_HTTP_GET_H_
#define HOTFIRE_TESTS_METRICS_HTTP_GET_H_

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cctype>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"

namespace hotfire::metrics::testing {

// Percent-encoding of a query parameter's value (RFC 3986 unreserved characters kept).
inline std::string UrlEncode(const std::string& value) {
  std::string out;
  for (unsigned char c : value) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      static const char kHex[] = "0123456789ABCDEF";
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

inline absl::StatusOr<std::string> HttpGet(int port, const std::string& path) {
  const std::string url = absl::StrCat("http://127.0.0.1:", port, path);
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return absl::InternalError("socket() failed");
  timeval timeout{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return absl::UnavailableError(absl::StrCat(url, ": connect failed"));
  }
  const std::string request = absl::StrCat("GET ", path, " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n");
  if (::send(fd, request.data(), request.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(request.size())) {
    ::close(fd);
    return absl::UnavailableError(absl::StrCat(url, ": send failed"));
  }
  std::string answer;
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    answer.append(buffer, static_cast<size_t>(n));
  }
  ::close(fd);
  const size_t header_end = answer.find("\r\n\r\n");
  if (header_end == std::string::npos) return absl::UnavailableError(absl::StrCat(url, ": no HTTP answer"));
  const std::string status_line = answer.substr(0, answer.find("\r\n"));
  if (status_line.find(" 200") == std::string::npos) {
    return absl::FailedPreconditionError(
        absl::StrCat(url, ": ", status_line, ": ", answer.substr(header_end + 4, 500)));
  }
  return answer.substr(header_end + 4);
}

// A free loopback TCP port now (bound, read, closed: another process may take it before use).
inline int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  const int port = ntohs(addr.sin_port);
  ::close(fd);
  return port;
}

}  // namespace hotfire::metrics::testing

#endif  // HOTFIRE_TESTS_METRICS_HTTP_GET_H_
