// DashboardServer: the HTTP side of hotfire-dashboard, on civetweb. Serves the page (web/ and
// uPlot's dist files, a fixed list: nothing else on disk is reachable), a small JSON API and the
// SSE streams of live watches:
//
//   POST /api/login        {"token": "..."}  -> {"tenant","role"}; sets the HttpOnly cookie
//   POST /api/logout
//   GET  /api/me           -> {"tenant","role","backends":[...]} or 401
//   GET  /api/sessions     ?closed=0|1 -> merged list of every --hotfired (session_merge.h)
//   GET  /api/watch        ?backend=N&session=ID -> text/event-stream (Last-Event-ID resumes)
//   GET  /api/alarms       ?backend=N&session=ID -> {"session", "alarms"}: a closed run's record
//   POST /api/acknowledge  {"backend","session_id","event_id","by","note"} -> the ACKNOWLEDGED event
//
// Every call to hotfired carries the logged-in browser's token; hotfired decides what it may see
// and do. POSTs need `Content-Type: application/json` and `X-Hotfire-Dashboard: 1` (a cross-site
// form can send neither) besides the SameSite=Strict cookie. Bounds: request bodies, SSE
// connections, live watches per login and in all, logins (browser_sessions.h).
//
// Start() once, then Stop() (or the destructor). Thread-safe: civetweb calls handlers from its
// worker threads.
#ifndef HOTFIRE_DASHBOARD_DASHBOARD_SERVER_H_
#define HOTFIRE_DASHBOARD_DASHBOARD_SERVER_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "hotfire/client/connection.h"
#include "hotfire/dashboard/live_watch.h"

namespace hotfire::dashboard {

struct DashboardOptions {
  std::string listen = "127.0.0.1:8080";  // host:port; port 0 picks a free one (see port())
  std::string tls_cert_file;              // PEM; with tls_key_file: HTTPS only
  std::string tls_key_file;
  std::string web_root;                   // folder with index.html, app.js, style.css
  std::string uplot_dist;                 // node_modules/uplot/dist
  std::vector<std::string> hotfired;      // addresses, in order (the page's backend index)
  client::ConnectionOptions connection;   // TLS and timeouts towards hotfired; token unused
  LiveWatchOptions watch;
  int max_browser_sessions = 64;
  absl::Duration login_idle_timeout = absl::Hours(12);
  absl::Duration login_max_lifetime = absl::Hours(24);
  int max_sse_clients = 32;
  int max_watches_per_login = 4;
  int max_watches = 32;
  int max_request_bytes = 16 << 10;
  int max_listed_sessions = 500;
  absl::Duration watch_idle_timeout = absl::Seconds(30);  // a watch nobody reads this long stops
};

class DashboardServer {
 public:
  explicit DashboardServer(DashboardOptions options);
  ~DashboardServer();
  DashboardServer(const DashboardServer&) = delete;
  DashboardServer& operator=(const DashboardServer&) = delete;

  // Checks the options, builds the channels and starts listening.
  absl::Status Start();
  void Stop();
  int port() const;           // the bound port, after Start
  std::string url() const;    // http(s)://host:port/

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_DASHBOARD_SERVER_H_
