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
// form can send neither) besides the SameSite=Strict cookie. Bounds: request bodies, live
// watches per login and in all, logins (browser_sessions.h), and what one client address may
// hold of the HTTP server (client_limits.h):
//
//   - workers: civetweb serves each connection on one of max_sse_clients + request_workers
//     threads; live views (SSE) take at most max_sse_clients of them, so page and API requests
//     always have request_workers threads whatever the live views hold;
//   - connections: at most max_connections_per_address at once from one address. One over the
//     limit is answered 429 and shut at once, before a worker waits for its request;
//   - time: a request's headers and body must arrive within request_timeout of the connection
//     (an idle or trickling client, slow-loris, is cut then); a write that cannot proceed that
//     long ends its connection (a live view nobody reads);
//   - live views: at most max_sse_per_address from one address (429) and max_sse_clients in all
//     (503), each refusal with Retry-After and a JSON {"error"} naming the limit's flag.
//
// HTTP only: TLS is terminated by a proxy in front (deploy/nginx/dashboard.conf,
// docs/dashboard.md). Connections from trusted_proxies are not limited per address (the proxy
// bounds its clients), and their live views count under the address the proxy sends as X-Real-IP.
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
  std::string web_root;                   // folder with index.html, app.js, style.css
  std::string uplot_dist;                 // node_modules/uplot/dist
  std::vector<std::string> hotfired;      // addresses, in order (the page's backend index)
  client::ConnectionOptions connection;   // TLS and timeouts towards hotfired; token unused
  LiveWatchOptions watch;
  int max_browser_sessions = 64;
  absl::Duration login_idle_timeout = absl::Hours(12);
  absl::Duration login_max_lifetime = absl::Hours(24);
  int max_sse_clients = 32;               // live views in all
  int max_sse_per_address = 8;            // live views of one client address
  int max_connections_per_address = 16;   // connections of one client address, of any kind
  int request_workers = 32;               // worker threads beyond max_sse_clients
  absl::Duration request_timeout = absl::Seconds(10);  // headers and body in; each write out
  std::vector<std::string> trusted_proxies;  // peer addresses (text) whose X-Real-IP is believed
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

  // Checks the options (InvalidArgument naming the flag), builds the channels and starts listening.
  absl::Status Start();
  void Stop();
  int port() const;           // the bound port, after Start
  std::string url() const;    // http://host:port/

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_DASHBOARD_SERVER_H_
