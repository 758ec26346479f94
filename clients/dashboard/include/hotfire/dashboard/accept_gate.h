// AcceptGate: decides, at accept(2), whether a new connection to the dashboard's HTTP port may
// have a worker, so that one client address cannot queue up the workers every viewer needs.
//
// Why at accept: civetweb 1.15 accepts on its master thread and hands each socket to a worker,
// which then waits up to request_timeout_ms for the request. Its init_connection callback runs
// on that worker before the wait, but without the peer's address (mg_get_request_info returns
// NULL until the connection is typed as a request) and without any way to close; the first
// callback that has the address comes after the request has arrived, too late for an idle or
// trickling client. No option of civetweb limits connections per address. So the dashboard
// wraps the C library's accept() (this file defines `accept`, which the dynamic linker binds
// libcivetweb's calls to, ahead of libc's): while a gate is open on a listening port, each
// connection accepted on that port is passed to `admit` with its peer address; one refused is
// answered `refusal` (a complete HTTP response) and closed on the spot, and civetweb sees no
// connection (EAGAIN: it polls again). While no gate is open every accept() goes to libc
// unchanged. A gate judges every connection accepted in the process (the dashboard's only
// listener is civetweb's), so it is opened before civetweb starts and no connection escapes it.
//
// The admitted connection's end is civetweb's connection_close callback, which has the address
// (client_limits.h counts both). One gate at a time in a process (the dashboard runs one server).
// Thread-safe: accept() may be called from any thread; Open and Close are not called concurrently
// with each other.
#ifndef HOTFIRE_DASHBOARD_ACCEPT_GATE_H_
#define HOTFIRE_DASHBOARD_ACCEPT_GATE_H_

#include <functional>
#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace hotfire::dashboard {

struct AcceptGateOptions {
  // Called once per accepted connection with the peer's numeric address as civetweb reports it
  // ("127.0.0.2"; "::1" from a civetweb built with IPv6, which Debian 12's is not); true admits it.
  std::function<bool(const std::string& address)> admit;
  // Written (best effort, non-blocking) to a refused connection before it is closed; called with
  // the address.
  std::function<std::string(const std::string& address)> refusal;
};

// Opens the gate; FailedPrecondition if one is open already or the C library's accept cannot be
// found behind the wrapper.
absl::Status OpenAcceptGate(AcceptGateOptions options);
// Closes it and waits for accept() calls inside it to return; afterwards accept() is libc's.
void CloseAcceptGate();

// The numeric text of a socket address exactly as civetweb writes mg_request_info.remote_addr
// (getnameinfo, NI_NUMERICHOST); empty for families other than IPv4 and IPv6.
std::string AddressText(const void* sockaddr_storage_ptr);

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_ACCEPT_GATE_H_
