// hotfire-dashboard: the live web dashboard of hotfired sessions (docs/dashboard.md). Serves the
// page on --listen (loopback by default), logs people in with their hotfired token and follows
// sessions of every --hotfired for them. Stops on SIGINT/SIGTERM.
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "hotfire/cmdline/daemon_flags.h"
#include "hotfire/dashboard/dashboard_server.h"
#include "hotfire/dashboard/web_root.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:8080", "host:port to serve the page on (port 0: any free port)");
ABSL_FLAG(std::string, port_file, "", "if set, the chosen port is written to this file once listening");
ABSL_FLAG(std::string, hotfired, "127.0.0.1:50051", "hotfired addresses, comma-separated; their sessions are merged");
// Kept so that a flag file written for an older dashboard gets a message naming the replacement
// rather than "unknown flag".
ABSL_FLAG(std::string, tls_cert, "", "no longer served here: terminate TLS in nginx (deploy/nginx/dashboard.conf)");
ABSL_FLAG(std::string, tls_key, "", "no longer served here: terminate TLS in nginx (deploy/nginx/dashboard.conf)");
ABSL_FLAG(std::string, hotfired_tls_ca, "", "PEM CA bundle to verify hotfired with (TLS towards hotfired)");
ABSL_FLAG(std::string, web_root, "",
          "folder with index.html, app.js, style.css (default: <prefix>/share/hotfire/dashboard beside an installed "
          "program, else the sources' web/ folder)");
ABSL_FLAG(std::string, uplot_dist, "", "uPlot's dist folder (default: <web_root>/node_modules/uplot/dist)");
ABSL_FLAG(double, points_per_second, 50, "points per second of sample time asked of hotfired's watch (decimation)");
ABSL_FLAG(double, history_s, 3600, "seconds of sample time a new view starts back (within hotfired's replay buffer)");
ABSL_FLAG(int32_t, max_sse_clients, 32, "live views (SSE connections) served at once, from all addresses (503 beyond)");
ABSL_FLAG(int32_t, max_sse_per_address, 8, "live views served at once to one client address (429 beyond)");
ABSL_FLAG(int32_t, max_connections_per_address, 16,
          "connections held at once by one client address, of any kind (beyond: answered 429 and closed at once)");
ABSL_FLAG(int32_t, request_workers, 32,
          "HTTP worker threads for page and API requests, beyond the --max_sse_clients the live views may hold");
ABSL_FLAG(double, request_timeout_s, 10,
          "seconds a connection has to send its whole request (idle and trickling clients are cut then), and "
          "that one write may block");
ABSL_FLAG(std::string, trusted_proxies, "",
          "comma-separated peer addresses of TLS-terminating proxies (nginx): not limited per address, their "
          "X-Real-IP names the client");
ABSL_FLAG(int32_t, max_browser_sessions, 64, "logins held at once (the idlest is logged out for a new one)");
ABSL_FLAG(int32_t, max_watches, 32, "hotfired watches held at once over all logins");

int main(int argc, char** argv) {
  hotfire::cmdline::ParseDaemonCommandLine(
      argc, argv,
      {.name = "hotfire-dashboard",
       .usage = "hotfire-dashboard --hotfired=HOST:PORT[,HOST:PORT...] [--listen=127.0.0.1:8080]\n"
                "The live web dashboard of hotfired sessions (docs/dashboard.md). Stops on SIGINT/SIGTERM.",
       .flags_file = __FILE__});
  hotfire::dashboard::DashboardOptions options;
  options.listen = absl::GetFlag(FLAGS_listen);
  if (!absl::GetFlag(FLAGS_tls_cert).empty() || !absl::GetFlag(FLAGS_tls_key).empty()) {
    std::fprintf(stderr,
                 "hotfire-dashboard: --tls_cert/--tls_key: the dashboard no longer serves HTTPS itself; serve plain "
                 "HTTP on loopback and terminate TLS in nginx in front of it (deploy/nginx/dashboard.conf, "
                 "docs/dashboard.md#https), with --trusted_proxies=127.0.0.1\n");
    return 2;
  }
  options.web_root = absl::GetFlag(FLAGS_web_root);
  if (options.web_root.empty()) {
    std::error_code error;  // no /proc: the compiled-in folder
    const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
    options.web_root = hotfire::dashboard::DefaultWebRoot(error ? "" : self.string(), HOTFIRE_DASHBOARD_WEB_DIR);
  }
  options.uplot_dist = absl::GetFlag(FLAGS_uplot_dist);
  if (options.uplot_dist.empty()) options.uplot_dist = options.web_root + "/node_modules/uplot/dist";
  for (absl::string_view a : absl::StrSplit(absl::GetFlag(FLAGS_hotfired), ',', absl::SkipWhitespace())) {
    options.hotfired.emplace_back(absl::StripAsciiWhitespace(a));
  }
  options.connection.tls_ca_file = absl::GetFlag(FLAGS_hotfired_tls_ca);
  const double points = absl::GetFlag(FLAGS_points_per_second);
  const double history = absl::GetFlag(FLAGS_history_s);
  if (!(points > 0 && points <= 10'000)) {
    std::fprintf(stderr, "hotfire-dashboard: --points_per_second: must be in (0, 10000], got %g\n", points);
    return 2;
  }
  if (!(history >= 0 && history <= 1e6)) {
    std::fprintf(stderr, "hotfire-dashboard: --history_s: must be in [0, 1e6], got %g\n", history);
    return 2;
  }
  options.watch.max_points_per_second = points;
  options.watch.history_s = history;
  options.max_sse_clients = absl::GetFlag(FLAGS_max_sse_clients);
  options.max_sse_per_address = absl::GetFlag(FLAGS_max_sse_per_address);
  options.max_connections_per_address = absl::GetFlag(FLAGS_max_connections_per_address);
  options.request_workers = absl::GetFlag(FLAGS_request_workers);
  const double request_timeout = absl::GetFlag(FLAGS_request_timeout_s);
  if (!(request_timeout >= 1 && request_timeout <= 300)) {
    std::fprintf(stderr, "hotfire-dashboard: --request_timeout_s: must be in [1, 300], got %g\n", request_timeout);
    return 2;
  }
  options.request_timeout = absl::Seconds(request_timeout);
  for (absl::string_view a : absl::StrSplit(absl::GetFlag(FLAGS_trusted_proxies), ',', absl::SkipWhitespace())) {
    options.trusted_proxies.emplace_back(absl::StripAsciiWhitespace(a));
  }
  options.max_browser_sessions = absl::GetFlag(FLAGS_max_browser_sessions);
  options.max_watches = absl::GetFlag(FLAGS_max_watches);
  if (options.max_sse_clients < 1 || options.max_sse_clients > 1000 || options.max_browser_sessions < 1 ||
      options.max_watches < 1) {
    std::fprintf(stderr, "hotfire-dashboard: --max_sse_clients (1..1000), --max_browser_sessions, --max_watches: >= 1\n");
    return 2;
  }

  sigset_t signals;  // taken by sigwait below: blocked before any thread starts
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  hotfire::dashboard::DashboardServer server(options);
  if (absl::Status s = server.Start(); !s.ok()) {
    std::fprintf(stderr, "hotfire-dashboard: %s\n", std::string(s.message()).c_str());
    return s.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;  // 2: a flag's value; restarting cannot help
  }
  if (const std::string port_file = absl::GetFlag(FLAGS_port_file); !port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    std::ofstream(tmp) << server.port() << "\n";
    std::rename(tmp.c_str(), port_file.c_str());
  }
  std::fprintf(stderr, "hotfire-dashboard: serving %s for %zu hotfired\n", server.url().c_str(), options.hotfired.size());
  int signal_number = 0;
  sigwait(&signals, &signal_number);
  std::fprintf(stderr, "hotfire-dashboard: stopping\n");
  server.Stop();
  return 0;
}
