#include "hotfire/dashboard/dashboard_server.h"

#include <arpa/inet.h>
#include <civetweb.h>
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <sys/socket.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "hotfire/client/session_client.h"
#include "hotfire/dashboard/browser_sessions.h"
#include "hotfire/dashboard/client_limits.h"
#include "hotfire/dashboard/accept_gate.h"
#include "hotfire/formats/json_writer.h"
#include "hotfire/dashboard/session_merge.h"
#include "hotfire/dashboard/sse_format.h"
#include "hotfire/dashboard/watch_json.h"

namespace hotfire::dashboard {

using formats::JsonWriter;
namespace {

constexpr char kCookieName[] = "hfd_session";
// /api/sessions?archived=1 lists at most this many archived runs per --hotfired (newest first).
constexpr int kArchivedPerBackend = 100;
// Seconds a refused live view or connection is told to wait (Retry-After).
constexpr int kRetryAfterSeconds = 10;

std::string Sv(absl::string_view s) { return std::string(s.data(), s.size()); }

absl::StatusOr<std::string> ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open (", std::strerror(errno), ")"));
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

int HttpCodeFor(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kOk:
      return 200;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
      return 400;
    case absl::StatusCode::kUnauthenticated:
      return 401;
    case absl::StatusCode::kPermissionDenied:
      return 403;
    case absl::StatusCode::kNotFound:
      return 404;
    case absl::StatusCode::kFailedPrecondition:
    case absl::StatusCode::kAlreadyExists:
    case absl::StatusCode::kAborted:  // a session lost with its instance (hotfire-reason session-lost)
      return 409;
    case absl::StatusCode::kResourceExhausted:
      return 429;
    case absl::StatusCode::kUnavailable:
      return 502;
    case absl::StatusCode::kDeadlineExceeded:
      return 504;
    default:
      return 500;
  }
}

const char* ReasonFor(int http) {
  switch (http) {
    case 200:
      return "OK";
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 409:
      return "Conflict";
    case 413:
      return "Payload Too Large";
    case 415:
      return "Unsupported Media Type";
    case 429:
      return "Too Many Requests";
    case 502:
      return "Bad Gateway";
    case 503:
      return "Service Unavailable";
    case 504:
      return "Gateway Timeout";
    default:
      return "Internal Server Error";
  }
}

// Headers every answer carries: nothing cached, nothing framed, no inline script.
constexpr char kCommonHeaders[] =
    "Cache-Control: no-store\r\n"
    "X-Content-Type-Options: nosniff\r\n"
    "X-Frame-Options: DENY\r\n"
    "Referrer-Policy: no-referrer\r\n"
    "Content-Security-Policy: default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; "
    "frame-ancestors 'none'\r\n"
    "Connection: close\r\n";

int Send(mg_connection* conn, int http, std::string_view content_type, std::string_view body,
         std::string_view extra_headers = "") {
  std::string head = absl::StrFormat("HTTP/1.1 %d %s\r\nContent-Type: %s\r\nContent-Length: %d\r\n%s", http,
                                     ReasonFor(http), Sv(absl::string_view(content_type.data(), content_type.size())),
                                     body.size(), kCommonHeaders);
  head.append(extra_headers);
  head += "\r\n";
  mg_write(conn, head.data(), head.size());
  mg_write(conn, body.data(), body.size());
  return http;
}

int SendJson(mg_connection* conn, int http, const std::string& json, std::string_view extra_headers = "") {
  return Send(conn, http, "application/json; charset=utf-8", json, extra_headers);
}

int SendError(mg_connection* conn, int http, std::string_view message, std::string_view extra_headers = "") {
  JsonWriter json;
  json.BeginObject().Key("error").String(message).EndObject();
  return SendJson(conn, http, json.str(), extra_headers);
}

bool ValidIpAddress(const std::string& text) {
  unsigned char buf[sizeof(in6_addr)];
  return inet_pton(AF_INET, text.c_str(), buf) == 1 || inet_pton(AF_INET6, text.c_str(), buf) == 1;
}

bool ValidSessionId(std::string_view id) {
  if (id.empty() || id.size() > 128) return false;
  for (char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '.' || c == ':' || c == '-';
    if (!ok) return false;
  }
  return true;
}

std::string QueryVar(const mg_request_info* ri, const char* name) {
  if (ri->query_string == nullptr) return "";
  char buf[256];
  const int n = mg_get_var(ri->query_string, std::strlen(ri->query_string), name, buf, sizeof buf);
  return n < 0 ? "" : std::string(buf, static_cast<size_t>(n));
}

const google::protobuf::Value* Field(const google::protobuf::Struct& s, const char* name) {
  auto it = s.fields().find(name);
  return it == s.fields().end() ? nullptr : &it->second;
}

std::string StringField(const google::protobuf::Struct& s, const char* name) {
  const google::protobuf::Value* v = Field(s, name);
  return v != nullptr && v->has_string_value() ? v->string_value() : "";
}

// A non-negative integer field, given as a JSON number or a decimal string.
std::optional<uint64_t> UintField(const google::protobuf::Struct& s, const char* name) {
  const google::protobuf::Value* v = Field(s, name);
  if (v == nullptr) return std::nullopt;
  if (v->kind_case() == google::protobuf::Value::kNumberValue) {
    const double d = v->number_value();
    if (!(d >= 0) || d > 9007199254740992.0 || std::floor(d) != d) return std::nullopt;
    return static_cast<uint64_t>(d);
  }
  uint64_t out = 0;
  if (v->has_string_value() && absl::SimpleAtoi(v->string_value(), &out)) return out;
  return std::nullopt;
}

}  // namespace

class DashboardServer::Impl {
 public:
  explicit Impl(DashboardOptions options)
      : options_(std::move(options)),
        logins_(static_cast<size_t>(options_.max_browser_sessions), options_.login_idle_timeout,
                options_.login_max_lifetime),
        limits_({.max_connections_per_address = options_.max_connections_per_address,
                 .max_sse_per_address = options_.max_sse_per_address,
                 .max_sse = options_.max_sse_clients}) {}

  ~Impl() { Stop(); }

  absl::Status Start();
  void Stop();
  int port() const { return port_; }
  std::string url() const;

 private:
  struct StaticFile {
    std::string content_type;
    std::string body;
  };

  static int HandleRequest(mg_connection* conn, void* self) { return static_cast<Impl*>(self)->Route(conn); }
  static Impl* Of(const mg_connection* conn) { return static_cast<Impl*>(mg_get_user_data(mg_get_context(conn))); }
  // The per-address connection count: accept_gate.h admits, civetweb's connection_close releases.
  bool AdmitConnection(const std::string& address);
  std::string ConnectionRefusal(const std::string& address) const;
  void OnConnectionClose(const mg_connection* conn);
  bool TrustedProxy(const char* address) const;
  // The client a request is from: its peer, or the X-Real-IP a trusted proxy sent.
  std::string ClientAddress(mg_connection* conn) const;
  // Whether the browser reached the dashboard over HTTPS: through a TLS-terminating proxy that
  // says so in X-Forwarded-Proto. Believed from any peer: it only adds Secure to the cookie,
  // which a client claiming it falsely denies itself.
  static bool BehindTls(mg_connection* conn);
  void LogRefusals();
  int Route(mg_connection* conn);
  int ServeStatic(mg_connection* conn, const std::string& path);
  int Login(mg_connection* conn);
  int Logout(mg_connection* conn);
  int Me(mg_connection* conn);
  int Sessions(mg_connection* conn);
  int Watch(mg_connection* conn);
  int Acknowledge(mg_connection* conn);
  int Alarms(mg_connection* conn);

  std::optional<BrowserSession> CurrentLogin(mg_connection* conn);
  // The body of a POST as a JSON object, with the checks that keep other sites out.
  absl::StatusOr<google::protobuf::Struct> ReadJsonBody(mg_connection* conn, int* http);
  client::SessionClient ClientFor(int backend, const std::string& token) const;
  absl::StatusOr<std::shared_ptr<LiveWatch>> AcquireWatch(const BrowserSession& login, int backend,
                                                          const std::string& session_id, bool fresh);
  void Reap();

  const DashboardOptions options_;
  BrowserSessions logins_;
  ClientLimits limits_;
  std::vector<std::shared_ptr<grpc::Channel>> channels_;
  std::map<std::string, StaticFile> files_;
  mg_context* ctx_ = nullptr;
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  bool gate_open_ = false;

  absl::Mutex watches_mu_;
  std::map<std::string, std::shared_ptr<LiveWatch>> watches_ ABSL_GUARDED_BY(watches_mu_);
  absl::Mutex reaper_mu_;
  bool reaper_stop_ ABSL_GUARDED_BY(reaper_mu_) = false;
  std::thread reaper_;
};

absl::Status DashboardServer::Impl::Start() {
  if (options_.hotfired.empty()) return absl::InvalidArgumentError("--hotfired: at least one address is required");
  if (absl::Status s = ClientLimits::Validate(limits_.options()); !s.ok()) return s;
  if (options_.request_workers < 1 || options_.max_sse_clients + options_.request_workers > 4096) {
    return absl::InvalidArgumentError(absl::StrCat("--request_workers (", options_.request_workers,
                                                   ") must be at least 1, and with --max_sse_clients (",
                                                   options_.max_sse_clients, ") at most 4096 threads"));
  }
  if (options_.request_timeout < absl::Seconds(1) || options_.request_timeout > absl::Seconds(300)) {
    return absl::InvalidArgumentError(absl::StrCat("--request_timeout_s: must be in [1, 300] seconds, got ",
                                                   absl::FormatDuration(options_.request_timeout)));
  }
  for (const std::string& proxy : options_.trusted_proxies) {
    if (!ValidIpAddress(proxy)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--trusted_proxies: '", proxy, "' is not a numeric IPv4 or IPv6 address"));
    }
  }
  for (const std::string& address : options_.hotfired) {
    client::ConnectionOptions c = options_.connection;
    c.target = address;
    absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = client::MakeChannel(c);
    if (!channel.ok()) return absl::InvalidArgumentError(absl::StrCat("--hotfired ", address, ": ", channel.status().message()));
    channels_.push_back(*std::move(channel));
  }
  const std::pair<const char*, const char*> web[] = {
      {"/index.html", "text/html; charset=utf-8"},
      {"/app.js", "text/javascript; charset=utf-8"},
      {"/style.css", "text/css; charset=utf-8"},
  };
  for (const auto& [name, type] : web) {
    absl::StatusOr<std::string> body = ReadWholeFile(options_.web_root + name);
    if (!body.ok()) return absl::NotFoundError(absl::StrCat("--web_root: ", body.status().message()));
    files_[name] = {type, *std::move(body)};
  }
  const std::pair<const char*, const char*> vendor[] = {
      {"uPlot.iife.min.js", "text/javascript; charset=utf-8"},
      {"uPlot.min.css", "text/css; charset=utf-8"},
  };
  for (const auto& [name, type] : vendor) {
    absl::StatusOr<std::string> body = ReadWholeFile(absl::StrCat(options_.uplot_dist, "/", name));
    if (!body.ok()) {
      return absl::NotFoundError(absl::StrCat("--uplot_dist: ", body.status().message(),
                                              "; run `npm ci` in clients/dashboard/web (scripts/install-deps.sh does)"));
    }
    files_[absl::StrCat("/vendor/", name)] = {type, *std::move(body)};
  }

  // One worker per connection from accept to close (keep-alive off: one request each). Live views
  // hold theirs while watched and take at most max_sse_clients; request_workers more serve
  // everything else. request_timeout_ms bounds, from the connection's start, the wait for a
  // request's headers (an idle connection, a slow-loris) and for its body, and each write.
  const std::string threads = absl::StrCat(options_.max_sse_clients + options_.request_workers);
  const std::string max_request = absl::StrCat(options_.max_request_bytes);
  const std::string timeout_ms = absl::StrCat(absl::ToInt64Milliseconds(options_.request_timeout));
  std::vector<const char*> civet = {"listening_ports",    options_.listen.c_str(), "num_threads",       threads.c_str(),
                                    "max_request_size",   max_request.c_str(),     "request_timeout_ms", timeout_ms.c_str(),
                                    "enable_keep_alive", "no",                    nullptr};
  mg_callbacks callbacks{};
  callbacks.log_message = [](const mg_connection*, const char* message) {
    std::fprintf(stderr, "hotfire-dashboard: http: %s\n", message);
    return 1;
  };
  callbacks.connection_close = [](const mg_connection* conn) { Of(conn)->OnConnectionClose(conn); };
  // Opened before civetweb accepts anything, so that every connection it closes was counted.
  if (absl::Status s = OpenAcceptGate({.admit = [this](const std::string& a) { return AdmitConnection(a); },
                                       .refusal = [this](const std::string& a) { return ConnectionRefusal(a); }});
      !s.ok()) {
    return s;
  }
  gate_open_ = true;
  ctx_ = mg_start(&callbacks, this, civet.data());
  if (ctx_ == nullptr) {
    CloseAcceptGate();
    gate_open_ = false;
    return absl::UnavailableError(absl::StrCat("--listen ", options_.listen,
                                               ": the HTTP server did not start (port in use or bad address; see the "
                                               "lines above)"));
  }
  mg_server_port ports[4];
  const int n = mg_get_server_ports(ctx_, 4, ports);
  port_ = n > 0 ? ports[0].port : 0;
  mg_set_request_handler(ctx_, "/", &Impl::HandleRequest, this);
  reaper_ = std::thread([this] {
    absl::MutexLock lock(&reaper_mu_);
    auto stop = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(reaper_mu_) { return reaper_stop_; };
    for (int tick = 1; !reaper_mu_.AwaitWithTimeout(absl::Condition(&stop), absl::Seconds(1)); ++tick) {
      reaper_mu_.Unlock();
      Reap();
      if (tick % 10 == 0) LogRefusals();
      reaper_mu_.Lock();
    }
  });
  return absl::OkStatus();
}

void DashboardServer::Impl::Stop() {
  if (ctx_ == nullptr) return;
  stopping_ = true;
  mg_stop(ctx_);  // waits for the handlers; SSE loops see stopping_ within a second
  ctx_ = nullptr;
  if (gate_open_) CloseAcceptGate();  // after civetweb's master thread, its only caller, is gone
  gate_open_ = false;
  {
    absl::MutexLock lock(&reaper_mu_);
    reaper_stop_ = true;
  }
  if (reaper_.joinable()) reaper_.join();
  std::map<std::string, std::shared_ptr<LiveWatch>> watches;
  {
    absl::MutexLock lock(&watches_mu_);
    watches.swap(watches_);
  }
  watches.clear();  // cancels and joins each watch
}

std::string DashboardServer::Impl::url() const {
  std::string host = options_.listen.substr(0, options_.listen.rfind(':'));
  return absl::StrCat("http://", host, ":", port_, "/");
}

bool DashboardServer::Impl::TrustedProxy(const char* address) const {
  for (const std::string& proxy : options_.trusted_proxies) {
    if (proxy == address) return true;
  }
  return false;
}

bool DashboardServer::Impl::AdmitConnection(const std::string& address) {
  return TrustedProxy(address.c_str()) || limits_.AdmitConnection(address);  // a proxy limits its own clients
}

// A complete answer for a connection refused at accept: nobody in a flood reads it, a browser
// over the limit may.
std::string DashboardServer::Impl::ConnectionRefusal(const std::string& address) const {
  JsonWriter json;
  json.BeginObject()
      .Key("error")
      .String(absl::StrCat("your address (", address, ") already has ", options_.max_connections_per_address,
                           " connections open to the dashboard (--max_connections_per_address); close some tabs"))
      .EndObject();
  return absl::StrFormat(
      "HTTP/1.1 429 Too Many Requests\r\nContent-Type: application/json; charset=utf-8\r\nContent-Length: %d\r\n"
      "Retry-After: %d\r\n%s\r\n%s",
      json.str().size(), kRetryAfterSeconds, kCommonHeaders, json.str());
}

void DashboardServer::Impl::OnConnectionClose(const mg_connection* conn) {
  // The request info (with the address) is there for every connection a worker served, which is
  // every one that reaches this callback without TLS.
  const mg_request_info* ri = mg_get_request_info(conn);
  if (ri == nullptr) {
    std::fprintf(stderr, "hotfire-dashboard: a connection closed without its address; its count is kept\n");
    return;
  }
  if (!TrustedProxy(ri->remote_addr)) limits_.ReleaseConnection(ri->remote_addr);
}

std::string DashboardServer::Impl::ClientAddress(mg_connection* conn) const {
  const mg_request_info* ri = mg_get_request_info(conn);
  if (TrustedProxy(ri->remote_addr)) {
    const char* real = mg_get_header(conn, "X-Real-IP");
    if (real != nullptr && std::strlen(real) <= INET6_ADDRSTRLEN && ValidIpAddress(real)) return real;
  }
  return ri->remote_addr;
}

bool DashboardServer::Impl::BehindTls(mg_connection* conn) {
  const char* proto = mg_get_header(conn, "X-Forwarded-Proto");
  return proto != nullptr && absl::EqualsIgnoreCase(proto, "https");
}

void DashboardServer::Impl::LogRefusals() {
  const ClientLimits::Refusals refused = limits_.TakeRefusals();
  if (refused.connections == 0 && refused.sse == 0) return;
  std::fprintf(stderr,
               "hotfire-dashboard: refused %llu connections over --max_connections_per_address (%d) and %llu live "
               "views over --max_sse_per_address (%d) or --max_sse_clients (%d) in the last 10 s; the last from %s\n",
               static_cast<unsigned long long>(refused.connections), options_.max_connections_per_address,
               static_cast<unsigned long long>(refused.sse), options_.max_sse_per_address, options_.max_sse_clients,
               refused.last_address.c_str());
}

void DashboardServer::Impl::Reap() {
  const absl::Time now = absl::Now();
  logins_.Sweep(now);
  std::vector<std::shared_ptr<LiveWatch>> done;
  {
    absl::MutexLock lock(&watches_mu_);
    for (auto it = watches_.begin(); it != watches_.end();) {
      const std::string login = it->first.substr(0, it->first.find('|'));
      const bool idle = it->second->readers() == 0 && now - it->second->last_reader_time() > options_.watch_idle_timeout;
      if (idle || !logins_.Contains(login)) {
        done.push_back(std::move(it->second));
        it = watches_.erase(it);
      } else {
        ++it;
      }
    }
  }
  done.clear();  // outside the lock: each joins its thread
}

client::SessionClient DashboardServer::Impl::ClientFor(int backend, const std::string& token) const {
  client::ConnectionOptions c = options_.connection;
  c.target = options_.hotfired[static_cast<size_t>(backend)];
  c.token = token;
  return client::SessionClient(channels_[static_cast<size_t>(backend)], std::move(c));
}

std::optional<BrowserSession> DashboardServer::Impl::CurrentLogin(mg_connection* conn) {
  const char* cookies = mg_get_header(conn, "Cookie");
  if (cookies == nullptr) return std::nullopt;
  char id[80];
  if (mg_get_cookie(cookies, kCookieName, id, sizeof id) <= 0) return std::nullopt;
  return logins_.Find(id, absl::Now());
}

absl::StatusOr<google::protobuf::Struct> DashboardServer::Impl::ReadJsonBody(mg_connection* conn, int* http) {
  const mg_request_info* ri = mg_get_request_info(conn);
  const char* type = mg_get_header(conn, "Content-Type");
  const char* marker = mg_get_header(conn, "X-Hotfire-Dashboard");
  if (type == nullptr || !absl::StartsWith(type, "application/json") || marker == nullptr) {
    *http = 415;
    return absl::InvalidArgumentError(
        "POST needs Content-Type: application/json and the header X-Hotfire-Dashboard: 1 (the page sends both)");
  }
  if (ri->content_length < 0 || ri->content_length > options_.max_request_bytes) {
    *http = 413;
    return absl::InvalidArgumentError(absl::StrCat("request body: ", ri->content_length, " bytes; the limit is ",
                                                   options_.max_request_bytes, " (max_request_bytes)"));
  }
  std::string body(static_cast<size_t>(ri->content_length), '\0');
  size_t got = 0;
  while (got < body.size()) {
    const int n = mg_read(conn, body.data() + got, body.size() - got);
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  body.resize(got);
  google::protobuf::Struct parsed;
  if (!google::protobuf::util::JsonStringToMessage(body, &parsed).ok()) {
    *http = 400;
    return absl::InvalidArgumentError("request body: not a JSON object");
  }
  return parsed;
}

int DashboardServer::Impl::Route(mg_connection* conn) {
  const mg_request_info* ri = mg_get_request_info(conn);
  const std::string path = ri->local_uri != nullptr ? ri->local_uri : "/";
  const std::string method = ri->request_method != nullptr ? ri->request_method : "";
  const bool get = method == "GET", post = method == "POST";
  if (path == "/api/login" && post) return Login(conn);
  if (path == "/api/logout" && post) return Logout(conn);
  if (path == "/api/me" && get) return Me(conn);
  if (path == "/api/sessions" && get) return Sessions(conn);
  if (path == "/api/watch" && get) return Watch(conn);
  if (path == "/api/acknowledge" && post) return Acknowledge(conn);
  if (path == "/api/alarms" && get) return Alarms(conn);
  if (absl::StartsWith(path, "/api/")) return SendError(conn, 404, absl::StrCat(method, " ", path, ": no such API call"));
  if (!get && method != "HEAD") return SendError(conn, 405, absl::StrCat(method, ": only GET serves the page"));
  return ServeStatic(conn, path == "/" ? "/index.html" : path);
}

int DashboardServer::Impl::ServeStatic(mg_connection* conn, const std::string& path) {
  auto it = files_.find(path);
  if (it == files_.end()) return SendError(conn, 404, absl::StrCat(path, ": not found"));
  return Send(conn, 200, it->second.content_type, it->second.body);
}

int DashboardServer::Impl::Login(mg_connection* conn) {
  int http = 400;
  absl::StatusOr<google::protobuf::Struct> body = ReadJsonBody(conn, &http);
  if (!body.ok()) return SendError(conn, http, Sv(body.status().message()));
  std::string token = StringField(*body, "token");
  while (!token.empty() && (token.back() == ' ' || token.back() == '\n' || token.back() == '\r')) token.pop_back();
  while (!token.empty() && token.front() == ' ') token.erase(0, 1);
  if (token.empty() || token.size() > 512) return SendError(conn, 400, "token: required, at most 512 characters");
  for (char c : token) {
    if (c < 0x21 || c > 0x7E) return SendError(conn, 400, "token: printable ASCII only");
  }
  absl::Status last = absl::UnavailableError("no hotfired configured");
  for (size_t b = 0; b < channels_.size(); ++b) {
    absl::StatusOr<v1::ServerInfo> info = ClientFor(static_cast<int>(b), token).GetServerInfo();
    if (!info.ok()) {
      if (last.code() != absl::StatusCode::kUnauthenticated) last = info.status();
      continue;
    }
    absl::StatusOr<BrowserSession> login = logins_.Create(token, info->tenant(), info->role(), absl::Now());
    if (!login.ok()) return SendError(conn, 500, Sv(login.status().message()));
    std::fprintf(stderr, "hotfire-dashboard: login: tenant %s role %s (browser sessions: %zu)\n",
                 info->tenant().c_str(), info->role().c_str(), logins_.size());
    const std::string cookie =
        absl::StrCat("Set-Cookie: ", kCookieName, "=", login->id, "; Path=/; HttpOnly; SameSite=Strict; Max-Age=",
                     absl::ToInt64Seconds(options_.login_max_lifetime), BehindTls(conn) ? "; Secure" : "", "\r\n");
    JsonWriter json;
    json.BeginObject().Key("tenant").String(info->tenant()).Key("role").String(info->role()).EndObject();
    return SendJson(conn, 200, json.str(), cookie);
  }
  if (last.code() == absl::StatusCode::kUnauthenticated) {
    return SendError(conn, 401, absl::StrCat("hotfired refused this token: ", Sv(last.message())));
  }
  return SendError(conn, HttpCodeFor(last.code()),
                   absl::StrCat("no hotfired could check the token: ", Sv(last.message())));
}

int DashboardServer::Impl::Logout(mg_connection* conn) {
  if (std::optional<BrowserSession> login = CurrentLogin(conn)) logins_.Remove(login->id);
  const std::string cookie = absl::StrCat("Set-Cookie: ", kCookieName, "=; Path=/; HttpOnly; SameSite=Strict; Max-Age=0\r\n");
  return SendJson(conn, 200, "{}", cookie);
}

int DashboardServer::Impl::Me(mg_connection* conn) {
  std::optional<BrowserSession> login = CurrentLogin(conn);
  if (!login) return SendError(conn, 401, "not logged in");
  JsonWriter json;
  json.BeginObject().Key("tenant").String(login->tenant).Key("role").String(login->role);
  json.Key("backends").BeginArray();
  for (const std::string& a : options_.hotfired) json.String(a);
  json.EndArray();
  // What the page can say when a live view is refused (EventSource cannot read the 429/503).
  const ClientUsage usage = limits_.Usage(ClientAddress(conn));
  json.Key("live_views").BeginObject();
  json.Key("yours").Int(usage.sse).Key("per_address").Int(options_.max_sse_per_address);
  json.Key("all").Int(usage.sse_all).Key("limit").Int(options_.max_sse_clients).EndObject();
  json.EndObject();
  return SendJson(conn, 200, json.str());
}

int DashboardServer::Impl::Sessions(mg_connection* conn) {
  std::optional<BrowserSession> login = CurrentLogin(conn);
  if (!login) return SendError(conn, 401, "not logged in");
  const mg_request_info* ri = mg_get_request_info(conn);
  const bool closed = QueryVar(ri, "closed") != "0";
  const bool archived = QueryVar(ri, "archived") == "1";
  std::vector<BackendListing> listings;
  for (size_t b = 0; b < channels_.size(); ++b) {
    const client::SessionClient client = ClientFor(static_cast<int>(b), login->token);
    BackendListing listing{static_cast<int>(b), options_.hotfired[b], std::vector<v1::Session>{}, archived};
    if (archived) {
      // The archive holds every run ever closed: list the newest kArchivedPerBackend, asking for
      // one more to know whether there were more (the page then says the list is cut).
      v1::ListSessionsRequest request;
      request.set_archived(true);
      request.set_page_size(kArchivedPerBackend + 1);
      listing.sessions = client.ListAll(std::move(request), kArchivedPerBackend + 1);
      if (listing.sessions.ok() && listing.sessions->size() > static_cast<size_t>(kArchivedPerBackend)) {
        listing.sessions->resize(kArchivedPerBackend);
        listing.truncated = true;
      }
    } else {
      listing.sessions = client.ListAll(closed, 100);
    }
    listings.push_back(std::move(listing));
  }
  const MergedSessions merged = MergeSessionLists(listings, static_cast<size_t>(options_.max_listed_sessions));
  JsonWriter json;
  json.BeginObject().Key("sessions").BeginArray();
  for (const MergedSession& m : merged.sessions) WriteSessionJson(m.session, m.backend, /*details=*/false, json);
  json.EndArray().Key("truncated").Bool(merged.truncated).Key("errors").BeginArray();
  for (const std::string& e : merged.errors) json.String(e);
  json.EndArray().EndObject();
  return SendJson(conn, 200, json.str());
}

absl::StatusOr<std::shared_ptr<LiveWatch>> DashboardServer::Impl::AcquireWatch(const BrowserSession& login, int backend,
                                                                             const std::string& session_id, bool fresh) {
  const std::string key = absl::StrCat(login.id, "|", backend, "|", session_id);
  std::shared_ptr<LiveWatch> replaced;  // destroyed after the lock is released
  std::shared_ptr<LiveWatch> evicted;
  absl::MutexLock lock(&watches_mu_);
  auto it = watches_.find(key);
  if (it != watches_.end()) {
    if (!(fresh && it->second->ended())) return it->second;
    replaced = std::move(it->second);
    watches_.erase(it);
  }
  // Room: per login, then in all; an unread watch makes way, a read one does not. (Called under the
  // lock above: the annotation tells clang's analysis, which does not look into a lambda's caller.)
  auto make_room = [&](bool same_login_only, int limit) ABSL_EXCLUSIVE_LOCKS_REQUIRED(watches_mu_) -> bool {
    int count = 0;
    auto idlest = watches_.end();
    for (auto w = watches_.begin(); w != watches_.end(); ++w) {
      if (same_login_only && !absl::StartsWith(w->first, login.id + "|")) continue;
      ++count;
      if (w->second->readers() == 0 &&
          (idlest == watches_.end() || w->second->last_reader_time() < idlest->second->last_reader_time())) {
        idlest = w;
      }
    }
    if (count < limit) return true;
    if (idlest == watches_.end()) return false;
    evicted = std::move(idlest->second);
    watches_.erase(idlest);
    return true;
  };
  if (!make_room(true, options_.max_watches_per_login)) {
    return absl::ResourceExhaustedError(absl::StrCat("this login already follows ", options_.max_watches_per_login,
                                                     " sessions live (max_watches_per_login); close a tab"));
  }
  if (!make_room(false, options_.max_watches)) {
    return absl::ResourceExhaustedError(
        absl::StrCat("the dashboard already follows ", options_.max_watches, " sessions live (max_watches)"));
  }
  auto watch = std::make_shared<LiveWatch>(ClientFor(backend, login.token), backend, session_id, options_.watch);
  watches_[key] = watch;
  return watch;
}

int DashboardServer::Impl::Watch(mg_connection* conn) {
  std::optional<BrowserSession> login = CurrentLogin(conn);
  if (!login) return SendError(conn, 401, "not logged in");
  const mg_request_info* ri = mg_get_request_info(conn);
  int backend = -1;
  if (!absl::SimpleAtoi(QueryVar(ri, "backend"), &backend) || backend < 0 ||
      backend >= static_cast<int>(channels_.size())) {
    return SendError(conn, 400, absl::StrCat("backend: must be 0..", channels_.size() - 1));
  }
  const std::string session_id = QueryVar(ri, "session");
  if (!ValidSessionId(session_id)) return SendError(conn, 400, "session: a session id ([A-Za-z0-9_.:-], at most 128)");
  const char* header = mg_get_header(conn, "Last-Event-ID");
  const std::string resume = header != nullptr ? std::string(header) : QueryVar(ri, "last_event_id");
  absl::StatusOr<uint64_t> last_id = ParseLastEventId(resume);
  if (!last_id.ok()) return SendError(conn, 400, Sv(last_id.status().message()));

  const std::string client = ClientAddress(conn);
  if (absl::Status admitted = limits_.AcquireSse(client); !admitted.ok()) {
    const int http = admitted.code() == absl::StatusCode::kResourceExhausted ? 429 : 503;  // this address : all
    return SendError(conn, http, Sv(admitted.message()), absl::StrCat("Retry-After: ", kRetryAfterSeconds, "\r\n"));
  }
  struct Release {
    ClientLimits* limits;
    const std::string& client;
    ~Release() { limits->ReleaseSse(client); }
  } release{&limits_, client};
  absl::StatusOr<std::shared_ptr<LiveWatch>> watch = AcquireWatch(*login, backend, session_id, *last_id == 0);
  if (!watch.ok()) return SendError(conn, HttpCodeFor(watch.status().code()), Sv(watch.status().message()));
  (*watch)->AddReader(absl::Now());
  struct Leave {
    LiveWatch* w;
    ~Leave() { w->RemoveReader(absl::Now()); }
  } leave{watch->get()};

  std::string head = absl::StrCat("HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nX-Accel-Buffering: no\r\n",
                                  kCommonHeaders, "\r\nretry: 2000\n\n");
  if (mg_write(conn, head.data(), head.size()) <= 0) return 200;
  uint64_t cursor = *last_id;
  absl::Time last_write = absl::Now();
  while (!stopping_.load()) {
    EventBuffer::Read read = (*watch)->buffer().ReadAfter(cursor, 512, absl::Seconds(1));
    std::string out;
    if (read.gap) {
      // The browser's position is gone (buffer overflow or another dashboard process): it starts
      // over from the oldest event held, after the session's latest header.
      out = "event: reset\ndata: {}\n\n";
      const std::string session = (*watch)->latest_session_json();
      if (!session.empty()) absl::StrAppend(&out, "event: session\ndata: ", session, "\n\n");
      const uint64_t oldest = (*watch)->buffer().oldest_id();
      cursor = oldest > 0 ? oldest - 1 : 0;
      read = (*watch)->buffer().ReadAfter(cursor, 512, absl::ZeroDuration());
    }
    for (const SseEvent& e : read.events) {
      out += FormatSseEvent(e);
      cursor = e.id;
    }
    const absl::Time now = absl::Now();
    if (out.empty() && now - last_write > absl::Seconds(15)) out = FormatSseComment("keepalive");
    if (!out.empty()) {
      if (mg_write(conn, out.data(), out.size()) <= 0) break;
      last_write = now;
    }
    if (read.closed) break;
    if (!logins_.Contains(login->id)) break;  // logged out
  }
  return 200;
}

int DashboardServer::Impl::Acknowledge(mg_connection* conn) {
  std::optional<BrowserSession> login = CurrentLogin(conn);
  if (!login) return SendError(conn, 401, "not logged in");
  int http = 400;
  absl::StatusOr<google::protobuf::Struct> body = ReadJsonBody(conn, &http);
  if (!body.ok()) return SendError(conn, http, Sv(body.status().message()));
  const std::optional<uint64_t> backend = UintField(*body, "backend");
  if (!backend || *backend >= channels_.size()) return SendError(conn, 400, "backend: must name a --hotfired index");
  const std::string session_id = StringField(*body, "session_id");
  if (!ValidSessionId(session_id)) return SendError(conn, 400, "session_id: a session id is required");
  const std::optional<uint64_t> event_id = UintField(*body, "event_id");
  if (!event_id || *event_id == 0) return SendError(conn, 400, "event_id: the id of the alarm's RAISED event");
  v1::Acknowledge ack;
  ack.set_event_id(*event_id);
  ack.set_by(StringField(*body, "by"));
  ack.set_note(StringField(*body, "note"));
  if (ack.by().empty()) return SendError(conn, 400, "by: your name is required; it goes into the run's record");
  absl::StatusOr<v1::AlarmEvent> event = ClientFor(static_cast<int>(*backend), login->token).AcknowledgeAlarm(session_id, ack);
  if (!event.ok()) {
    if (event.status().code() == absl::StatusCode::kPermissionDenied) {
      return SendError(conn, 403, absl::StrCat("acknowledging needs an operator (or writer) token; you are logged in as ",
                                               login->role, " of tenant ", login->tenant,
                                               ". hotfired: ", Sv(event.status().message())));
    }
    return SendError(conn, HttpCodeFor(event.status().code()), absl::StrCat("hotfired: ", Sv(event.status().message())));
  }
  std::fprintf(stderr, "hotfire-dashboard: alarm %llu of session %s acknowledged by %s (event %llu)\n",
               static_cast<unsigned long long>(*event_id), session_id.c_str(), ack.by().c_str(),
               static_cast<unsigned long long>(event->id()));
  JsonWriter json;
  json.BeginObject().Key("event_id").Uint(event->id()).Key("acknowledged_by").String(event->acknowledged_by()).EndObject();
  return SendJson(conn, 200, json.str());
}

// A closed run cannot be watched (hotfired: FAILED_PRECONDITION); its record still can be read:
// the session with its configuration and every alarm event, from ExportSession.
int DashboardServer::Impl::Alarms(mg_connection* conn) {
  std::optional<BrowserSession> login = CurrentLogin(conn);
  if (!login) return SendError(conn, 401, "not logged in");
  const mg_request_info* ri = mg_get_request_info(conn);
  int backend = -1;
  if (!absl::SimpleAtoi(QueryVar(ri, "backend"), &backend) || backend < 0 ||
      backend >= static_cast<int>(channels_.size())) {
    return SendError(conn, 400, absl::StrCat("backend: must be 0..", channels_.size() - 1));
  }
  const std::string session_id = QueryVar(ri, "session");
  if (!ValidSessionId(session_id)) return SendError(conn, 400, "session: a session id ([A-Za-z0-9_.:-], at most 128)");
  absl::StatusOr<v1::RunExport> bundle = ClientFor(backend, login->token).ExportSession(session_id);
  if (!bundle.ok()) {
    return SendError(conn, HttpCodeFor(bundle.status().code()), absl::StrCat("hotfired: ", Sv(bundle.status().message())));
  }
  const v1::Session& session = bundle->summary().session();
  JsonWriter json;
  json.BeginObject().Key("session");
  WriteSessionJson(session, backend, /*details=*/true, json);
  json.Key("alarms").BeginArray();
  for (const v1::AlarmEvent& e : bundle->summary().alarms()) {
    v1::WatchResponse r;
    *r.mutable_event() = e;
    json.Raw(WatchResponseJson(r, backend, session.record().t0_ns()));
  }
  json.EndArray().EndObject();
  return SendJson(conn, 200, json.str());
}

DashboardServer::DashboardServer(DashboardOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
DashboardServer::~DashboardServer() = default;
absl::Status DashboardServer::Start() { return impl_->Start(); }
void DashboardServer::Stop() { impl_->Stop(); }
int DashboardServer::port() const { return impl_->port(); }
std::string DashboardServer::url() const { return impl_->url(); }

}  // namespace hotfire::dashboard
