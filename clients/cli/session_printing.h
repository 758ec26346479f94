// How the client commands (replay, sessions, watch) show sessions, alarm events and run
// summaries to a person: times relative to the run's T0 in seconds, flags by physical name.
// Free functions writing to a FILE*; thread-compatible.
#ifndef HOTFIRE_CLIENTS_CLI_SESSION_PRINTING_H_
#define HOTFIRE_CLIENTS_CLI_SESSION_PRINTING_H_

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "google/protobuf/message.h"
#include "hotfire/client/state_names.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::cli {

using client::SessionStateName;  // "open", "closed", ... (hotfire/client/state_names.h)
std::string RelativeSeconds(int64_t t_ns, int64_t t0_ns);    // "  35.120 s"
std::string TimestampText(const google::protobuf::Timestamp& t);  // RFC 3339 UTC, "-" if unset
// One line: "[  35.120 s] RAISED   rls_c p_out_below_model (s1)  event 3".
std::string EventLine(const v1::AlarmEvent& event, int64_t t0_ns);

void PrintSessionTable(std::FILE* out, const std::vector<v1::Session>& sessions);
void PrintSessionBlock(std::FILE* out, const v1::Session& session);
// A message (a session, an export) as protobuf JSON, field names as in the .proto, pretty-printed.
std::string MessageJson(const google::protobuf::Message& message);
// Counts and episodes of a run, one line each, then an episode table per detector.
void PrintSummary(std::FILE* out, const v1::RunSummary& summary);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_SESSION_PRINTING_H_
