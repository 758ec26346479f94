// The C functions of hotfire_c.h: each checks its pointers and lengths, calls the C++ code
// (capi_session.h) inside a try block, and turns an absl::Status into a hotfire_status and the
// calling thread's hotfire_last_error message. Nothing thrown and no C++ type leaves here.
#define HOTFIRE_C_BUILDING 1
#include "hotfire/hotfire_c.h"

#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/time.h"
#include "capi_session.h"
#include "hotfire/client/connection.h"
#include "hotfire/detector_output.h"
#include "hotfire/version.h"

// The handles are the C++ objects, under the C names.
struct hotfire_client {
  hotfire::capi::ClientSettings settings;
};
struct hotfire_session {
  std::unique_ptr<hotfire::capi::Session> session;
};

namespace {

using hotfire::DetectorState;
using hotfire::InputFault;

// The C enums are the core's numbers: hotfire_output.state is static_cast from DetectorState.
static_assert(HOTFIRE_STATE_WARMING_UP == static_cast<int>(DetectorState::kWarmingUp));
static_assert(HOTFIRE_STATE_CALIBRATING == static_cast<int>(DetectorState::kCalibrating));
static_assert(HOTFIRE_STATE_MONITORING == static_cast<int>(DetectorState::kMonitoring));
static_assert(HOTFIRE_STATE_DISARMED == static_cast<int>(DetectorState::kDisarmed));
static_assert(HOTFIRE_STATE_INPUT_INVALID == static_cast<int>(DetectorState::kInputInvalid));
static_assert(HOTFIRE_INPUT_FAULT_TIME_NOT_INCREASING == static_cast<int>(InputFault::kTimeNotIncreasing));
static_assert(HOTFIRE_INVALID_ARGUMENT == static_cast<int>(absl::StatusCode::kInvalidArgument));
static_assert(HOTFIRE_UNAUTHENTICATED == static_cast<int>(absl::StatusCode::kUnauthenticated));
// The layouts documented in hotfire_c.h, which ctypes, P/Invoke and LabVIEW clusters rely on.
static_assert(sizeof(hotfire_output) == 72);
static_assert(sizeof(hotfire_event) == 344);
static_assert(sizeof(hotfire_summary) == 128);
static_assert(std::is_trivially_copyable_v<hotfire_output> && std::is_trivially_copyable_v<hotfire_event>);

thread_local std::string last_error;

hotfire_status Fail(const absl::Status& status) {
  last_error = std::string(status.message());
  const int code = static_cast<int>(status.code());
  return code >= HOTFIRE_OK && code <= HOTFIRE_UNAUTHENTICATED ? static_cast<hotfire_status>(code) : HOTFIRE_UNKNOWN;
}

hotfire_status Invalid(std::string message) { return Fail(absl::InvalidArgumentError(std::move(message))); }

hotfire_status Ok() {
  last_error.clear();
  return HOTFIRE_OK;
}

// Runs `body` (returning hotfire_status); any exception becomes INTERNAL (RESOURCE_EXHAUSTED for
// memory) with its text, never an unwinding through a C caller's frames.
template <typename Body>
hotfire_status Guard(const char* function, Body&& body) noexcept {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return Fail(absl::ResourceExhaustedError(absl::StrCat(function, ": out of memory")));
  } catch (const std::exception& e) {
    return Fail(absl::InternalError(absl::StrCat(function, ": unexpected error: ", e.what())));
  } catch (...) {
    return Fail(absl::InternalError(absl::StrCat(function, ": unexpected error")));
  }
}

// A C string argument: NULL allowed or not, at most HOTFIRE_MAX_STRING_BYTES (or `max`) bytes.
// OK and *out set, or the INVALID_ARGUMENT naming `name`.
absl::Status TakeString(const char* s, const char* name, bool required, size_t max, std::string* out) {
  out->clear();
  if (s == nullptr) {
    return required ? absl::InvalidArgumentError(absl::StrCat(name, ": must not be NULL")) : absl::OkStatus();
  }
  const void* nul = std::memchr(s, '\0', max + 1);
  if (nul == nullptr) return absl::InvalidArgumentError(absl::StrCat(name, ": longer than ", max, " bytes"));
  out->assign(s, static_cast<const char*>(nul));
  if (required && out->empty()) return absl::InvalidArgumentError(absl::StrCat(name, ": must not be empty"));
  return absl::OkStatus();
}

// Seconds from a caller: 0 for `fallback`, otherwise finite and in (0, max].
absl::Status TakeSeconds(double s, const char* name, double max, absl::Duration fallback, absl::Duration* out) {
  if (s == 0) {
    *out = fallback;
    return absl::OkStatus();
  }
  if (!(s > 0 && s <= max)) {
    return absl::InvalidArgumentError(absl::StrCat(name, ": must be 0 (the default) or in (0, ", max, "] s, got ", s));
  }
  *out = absl::Seconds(s);
  return absl::OkStatus();
}

absl::Status TakeTimeout(int32_t ms, absl::Duration* out) {
  if (ms < 0 || ms > 600'000) return absl::InvalidArgumentError(absl::StrCat("timeout_ms: must be in [0, 600000], got ", ms));
  *out = absl::Milliseconds(ms);
  return absl::OkStatus();
}

}  // namespace

extern "C" {

int32_t hotfire_c_api_version(void) { return HOTFIRE_C_API_VERSION; }

const char* hotfire_build_version(void) {
  static const std::string* const text =
      new std::string(std::string(hotfire::Version()) + " (" + std::string(hotfire::BuildDescription()) + ")");
  return text->c_str();
}

const char* hotfire_last_error(void) { return last_error.c_str(); }

const char* hotfire_status_name(int32_t status) {
  static constexpr const char* kNames[] = {
      "OK",        "CANCELLED", "UNKNOWN",      "INVALID_ARGUMENT", "DEADLINE_EXCEEDED", "NOT_FOUND",
      "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION", "ABORTED",
      "OUT_OF_RANGE", "UNIMPLEMENTED", "INTERNAL", "UNAVAILABLE", "DATA_LOSS", "UNAUTHENTICATED"};
  if (status < 0 || status > HOTFIRE_UNAUTHENTICATED) return "UNKNOWN_STATUS";
  return kNames[status];
}

const char* hotfire_state_name(int32_t state) {
  if (state < HOTFIRE_STATE_WARMING_UP || state > HOTFIRE_STATE_INPUT_INVALID) return "unknown";
  return hotfire::DetectorStateName(static_cast<DetectorState>(state)).data();  // literals: NUL-terminated
}

const char* hotfire_input_fault_name(int32_t input_fault) {
  if (input_fault < HOTFIRE_INPUT_FAULT_NONE || input_fault > HOTFIRE_INPUT_FAULT_TIME_NOT_INCREASING) return "unknown";
  return hotfire::InputFaultName(static_cast<InputFault>(input_fault)).data();
}

hotfire_status hotfire_connect(const char* target, const char* token, const char* tls_ca_file, double call_timeout_s,
                               double give_up_s, hotfire_client** out) {
  return Guard("hotfire_connect", [&]() -> hotfire_status {
    if (out == nullptr) return Invalid("out: must not be NULL");
    *out = nullptr;
    hotfire::capi::ClientSettings settings;
    hotfire::client::ConnectionOptions& c = settings.connection;
    if (absl::Status s = TakeString(target, "target", true, HOTFIRE_MAX_STRING_BYTES, &c.target); !s.ok()) return Fail(s);
    if (absl::Status s = TakeString(token, "token", false, HOTFIRE_MAX_STRING_BYTES, &c.token); !s.ok()) return Fail(s);
    if (c.token.empty()) {
      if (const char* env = std::getenv("HOTFIRE_TOKEN"); env != nullptr) {
        if (absl::Status s = TakeString(env, "HOTFIRE_TOKEN", false, HOTFIRE_MAX_STRING_BYTES, &c.token); !s.ok()) {
          return Fail(s);
        }
      }
    }
    if (absl::Status s = TakeString(tls_ca_file, "tls_ca_file", false, HOTFIRE_MAX_STRING_BYTES, &c.tls_ca_file);
        !s.ok()) {
      return Fail(s);
    }
    if (absl::Status s = TakeSeconds(call_timeout_s, "call_timeout_s", 3600, absl::Seconds(10), &c.call_timeout); !s.ok()) {
      return Fail(s);
    }
    if (absl::Status s = TakeSeconds(give_up_s, "give_up_s", 86400, absl::Seconds(300), &settings.give_up); !s.ok()) {
      return Fail(s);
    }
    // Checks the options and reads the CA file now (a missing file: NOT_FOUND naming it).
    if (absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = hotfire::client::MakeChannel(c); !channel.ok()) {
      return Fail(channel.status());
    }
    *out = new hotfire_client{std::move(settings)};
    return Ok();
  });
}

void hotfire_client_free(hotfire_client* client) { delete client; }

namespace {

// What hotfire_session_open_kept adds to hotfire_session_open's arguments.
struct KeptArguments {
  const char* other_targets;
  double keep_max_mb;
  double move_after_s;
};

absl::StatusOr<hotfire::client::KeepRunOptions> KeepOptions(const KeptArguments& kept) {
  std::string targets;
  if (absl::Status s = TakeString(kept.other_targets, "other_targets", false, HOTFIRE_MAX_STRING_BYTES, &targets);
      !s.ok()) {
    return s;
  }
  if (!(kept.keep_max_mb > 0.0 && kept.keep_max_mb <= 1048576.0)) {
    return absl::InvalidArgumentError(absl::StrCat("keep_max_mb: must be in (0, 1048576] MiB, got ", kept.keep_max_mb));
  }
  if (!(kept.move_after_s > 0.0 && kept.move_after_s <= 3600.0)) {
    return absl::InvalidArgumentError(absl::StrCat("move_after_s: must be in (0, 3600] s, got ", kept.move_after_s));
  }
  hotfire::client::KeepRunOptions keep;
  keep.enabled = true;
  keep.max_bytes = static_cast<int64_t>(kept.keep_max_mb * (1 << 20));
  for (absl::string_view target : absl::StrSplit(targets, ',', absl::SkipWhitespace())) {
    keep.other_targets.emplace_back(absl::StripAsciiWhitespace(target));
  }
  keep.move_after = absl::Seconds(kept.move_after_s);
  return keep;
}

// hotfire_session_open and hotfire_session_open_kept (`kept` non-null): the arguments checked in
// their order, then the session opened.
hotfire_status OpenSession(hotfire_client* client, const char* run_id, const char* config_json, int32_t keep_outputs,
                           const KeptArguments* kept, hotfire_session** out) {
  if (out == nullptr) return Invalid("out: must not be NULL");
  *out = nullptr;
  if (client == nullptr) return Invalid("client: must not be NULL");
  std::string run, config;
  if (absl::Status s = TakeString(run_id, "run_id", true, HOTFIRE_MAX_STRING_BYTES, &run); !s.ok()) return Fail(s);
  if (absl::Status s = TakeString(config_json, "config_json", true, HOTFIRE_MAX_CONFIG_BYTES, &config); !s.ok()) {
    return Fail(s);
  }
  if (keep_outputs != 0 && keep_outputs != 1) return Invalid(absl::StrCat("keep_outputs: 0 or 1, got ", keep_outputs));
  hotfire::client::KeepRunOptions keep;  // not kept
  if (kept != nullptr) {
    absl::StatusOr<hotfire::client::KeepRunOptions> options = KeepOptions(*kept);
    if (!options.ok()) return Fail(options.status());
    keep = *std::move(options);
  }
  absl::StatusOr<std::unique_ptr<hotfire::capi::Session>> session =
      hotfire::capi::Session::Open(client->settings, run, config, keep_outputs == 1, keep);
  if (!session.ok()) return Fail(session.status());
  *out = new hotfire_session{*std::move(session)};
  return Ok();
}

}  // namespace

hotfire_status hotfire_session_open(hotfire_client* client, const char* run_id, const char* config_json,
                                    int32_t keep_outputs, hotfire_session** out) {
  return Guard("hotfire_session_open", [&]() -> hotfire_status {
    return OpenSession(client, run_id, config_json, keep_outputs, nullptr, out);
  });
}

hotfire_status hotfire_session_open_kept(hotfire_client* client, const char* run_id, const char* config_json,
                                         int32_t keep_outputs, const char* other_targets, double keep_max_mb,
                                         double move_after_s, hotfire_session** out) {
  return Guard("hotfire_session_open_kept", [&]() -> hotfire_status {
    const KeptArguments kept{other_targets, keep_max_mb, move_after_s};
    return OpenSession(client, run_id, config_json, keep_outputs, &kept, out);
  });
}

int32_t hotfire_session_moves(const hotfire_session* session) {
  return session == nullptr ? 0 : session->session->moves();
}

const char* hotfire_session_id(const hotfire_session* session) {
  return session == nullptr ? nullptr : session->session->id().c_str();
}

int32_t hotfire_session_channel_count(const hotfire_session* session) {
  return session == nullptr ? 0 : static_cast<int32_t>(session->session->channels().size());
}

const char* hotfire_session_channel_name(const hotfire_session* session, int32_t channel) {
  if (session == nullptr || channel < 0 || channel >= hotfire_session_channel_count(session)) return nullptr;
  return session->session->channels()[static_cast<size_t>(channel)].c_str();
}

int32_t hotfire_session_detector_count(const hotfire_session* session) {
  return session == nullptr ? 0 : session->session->detectors();
}

const char* hotfire_session_detector_name(const hotfire_session* session, int32_t detector) {
  if (session == nullptr || detector < 0 || detector >= session->session->detectors()) return nullptr;
  return session->session->detector(detector).name().c_str();
}

const char* hotfire_session_flag_name(const hotfire_session* session, int32_t detector, int32_t which) {
  if (session == nullptr || detector < 0 || detector >= session->session->detectors()) return nullptr;
  if (which == 1) return session->session->detector(detector).s1_flag().c_str();
  if (which == 2) return session->session->detector(detector).s2_flag().c_str();
  return nullptr;
}

hotfire_status hotfire_session_send(hotfire_session* session, const int64_t* t_ns, int64_t n_samples,
                                    const double* values, int32_t n_channels, int32_t layout,
                                    int64_t* first_sequence) {
  return Guard("hotfire_session_send", [&]() -> hotfire_status {
    if (session == nullptr) return Invalid("session: must not be NULL");
    if (t_ns == nullptr) return Invalid("t_ns: must not be NULL");
    if (values == nullptr) return Invalid("values: must not be NULL");
    absl::StatusOr<int64_t> sequence = session->session->Send(t_ns, n_samples, values, n_channels, layout);
    if (!sequence.ok()) return Fail(sequence.status());
    if (first_sequence != nullptr) *first_sequence = *sequence;
    return Ok();
  });
}

hotfire_status hotfire_session_read_outputs(hotfire_session* session, int64_t* t_ns, int64_t max_samples,
                                            hotfire_output* outputs, int64_t outputs_capacity, int32_t timeout_ms,
                                            int64_t* samples_read, int64_t* first_sequence) {
  return Guard("hotfire_session_read_outputs", [&]() -> hotfire_status {
    if (samples_read == nullptr) return Invalid("samples_read: must not be NULL");
    *samples_read = 0;
    if (session == nullptr) return Invalid("session: must not be NULL");
    if (max_samples > 0 && t_ns == nullptr) return Invalid("t_ns: must not be NULL");
    if (max_samples > 0 && outputs == nullptr) return Invalid("outputs: must not be NULL");
    absl::Duration timeout;
    if (absl::Status s = TakeTimeout(timeout_ms, &timeout); !s.ok()) return Fail(s);
    hotfire::capi::Inbox::Read read;
    if (absl::Status s = session->session->ReadOutputs(t_ns, max_samples, outputs, outputs_capacity, timeout, &read);
        !s.ok()) {
      return Fail(s);
    }
    *samples_read = read.count;
    if (first_sequence != nullptr) *first_sequence = read.first_sequence;
    return Ok();
  });
}

hotfire_status hotfire_session_read_events(hotfire_session* session, hotfire_event* events, int64_t capacity,
                                           int32_t timeout_ms, int64_t* events_read) {
  return Guard("hotfire_session_read_events", [&]() -> hotfire_status {
    if (events_read == nullptr) return Invalid("events_read: must not be NULL");
    *events_read = 0;
    if (session == nullptr) return Invalid("session: must not be NULL");
    if (capacity > 0 && events == nullptr) return Invalid("events: must not be NULL");
    absl::Duration timeout;
    if (absl::Status s = TakeTimeout(timeout_ms, &timeout); !s.ok()) return Fail(s);
    if (absl::Status s = session->session->ReadEvents(events, capacity, timeout, events_read); !s.ok()) return Fail(s);
    return Ok();
  });
}

hotfire_status hotfire_session_close(hotfire_session* session, const char* reason, hotfire_summary* summary) {
  return Guard("hotfire_session_close", [&]() -> hotfire_status {
    if (session == nullptr) return Invalid("session: must not be NULL");
    std::string why;
    if (absl::Status s = TakeString(reason, "reason", false, HOTFIRE_MAX_STRING_BYTES, &why); !s.ok()) return Fail(s);
    if (why.empty()) why = "closed through the C API";
    absl::StatusOr<hotfire_summary> closed = session->session->Close(why);
    if (!closed.ok()) return Fail(closed.status());
    if (summary != nullptr) *summary = *closed;
    return Ok();
  });
}

void hotfire_session_free(hotfire_session* session) {
  try {
    delete session;
  } catch (...) {  // a destructor that throws would end the caller's process: never let it out
  }
}

}  // extern "C"
