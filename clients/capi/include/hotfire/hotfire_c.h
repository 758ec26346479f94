/* hotfire_c.h: the C API of the Hotfire client, for programs that cannot link C++ (LabVIEW's Call
 * Library Function node, MATLAB's loadlibrary/calllib, .NET's P/Invoke, Python's ctypes, plain C).
 *
 * One bench run is one session on hotfired: connect, open a session for the run (idempotent on
 * its run id), send batches of samples, poll the per-sample outputs and the alarm events the
 * server sends back, close the session (which returns the run's counts). The stream under a
 * session resumes by itself when the connection breaks (hotfire::client::SampleStreamer): no
 * sample is lost or processed twice, and no output or event is delivered twice.
 *
 * Conventions (docs/c-api.md has the whole contract and examples):
 *  - Every function returns a hotfire_status: HOTFIRE_OK (0) or a gRPC/Abseil status code. On an
 *    error, hotfire_last_error() gives a message naming what was wrong and where; it belongs to
 *    the calling thread and stays valid until that thread's next call into this library.
 *  - Times are integer nanoseconds on the run's sample clock (the recording's time_ns column),
 *    strictly increasing over the run. Values are in each channel's unit as the run configuration
 *    declares it (the server converts, as `hotfire detect` does).
 *  - Output parameters are written only on HOTFIRE_OK (counts are set to 0 on an error).
 *  - Strings are UTF-8, NUL-terminated. Strings this library returns are owned by the handle
 *    that returned them and stay valid until it is freed.
 *  - No callback into the caller's code, no C++ exception and no gRPC type crosses this
 *    interface; every pointer and length is checked (a NULL where an array is needed is
 *    HOTFIRE_INVALID_ARGUMENT, never a crash), and every size the caller controls is bounded
 *    (the HOTFIRE_MAX_* values below).
 *
 * Thread-safety: a hotfire_client may be shared by threads and sessions. A hotfire_session's
 * send, read and info functions may be called from different threads at the same time (e.g. an
 * acquisition loop sending while a display loop reads); hotfire_session_close and
 * hotfire_session_free must not run concurrently with any other call on that session.
 *
 * Stability: the library is libhotfire_c.so.1. Within soname 1, functions and enum values are
 * only ever added, never changed or removed, and the structs keep their layout (they end with
 * reserved fields for that reason). HOTFIRE_C_API_VERSION is the header's version; compare it
 * with hotfire_c_api_version() to check the library a program loaded.
 *
 * This header compiles as C99 and as C++. */
#ifndef HOTFIRE_HOTFIRE_C_H_
#define HOTFIRE_HOTFIRE_C_H_

#include <stddef.h>
#include <stdint.h>

#if defined(HOTFIRE_C_BUILDING) && defined(__GNUC__)
#define HOTFIRE_C_EXPORT __attribute__((visibility("default")))
#else
#define HOTFIRE_C_EXPORT
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* Major * 10000 + minor * 100 + patch. */
#define HOTFIRE_C_API_VERSION 10100 /* 1.1.0: hotfire_session_open_kept, hotfire_session_moves */

/* Status codes: the gRPC/Abseil codes, number for number. */
typedef enum hotfire_status {
  HOTFIRE_OK = 0,
  HOTFIRE_CANCELLED = 1,
  HOTFIRE_UNKNOWN = 2,
  HOTFIRE_INVALID_ARGUMENT = 3,    /* a bad argument or input: the message names it */
  HOTFIRE_DEADLINE_EXCEEDED = 4,   /* a call or a read timed out */
  HOTFIRE_NOT_FOUND = 5,
  HOTFIRE_ALREADY_EXISTS = 6,
  HOTFIRE_PERMISSION_DENIED = 7,   /* the token's role may not do this */
  HOTFIRE_RESOURCE_EXHAUSTED = 8,  /* a bound: a quota, or unread outputs past HOTFIRE_MAX_UNREAD_OUTPUTS */
  HOTFIRE_FAILED_PRECONDITION = 9, /* wrong order of calls (send after close), or the session is closed */
  HOTFIRE_ABORTED = 10,            /* another client took the session's stream over, or the session was lost */
  HOTFIRE_OUT_OF_RANGE = 11,
  HOTFIRE_UNIMPLEMENTED = 12,
  HOTFIRE_INTERNAL = 13,
  HOTFIRE_UNAVAILABLE = 14,        /* the server cannot be reached (after retrying for give_up_s) */
  HOTFIRE_DATA_LOSS = 15,
  HOTFIRE_UNAUTHENTICATED = 16     /* no token, or a token the server does not know */
} hotfire_status;

/* Bounds on what a caller passes (checked: HOTFIRE_INVALID_ARGUMENT past them). */
#define HOTFIRE_MAX_STRING_BYTES 4096           /* target, token, file names, run id, reason */
#define HOTFIRE_MAX_CONFIG_BYTES (4 * 1024 * 1024) /* the run configuration's JSON text */
#define HOTFIRE_MAX_BATCH_SAMPLES 100000        /* samples in one hotfire_session_send (the server may allow fewer) */
/* Detector outputs (samples x detectors) received and not yet read: a send that could take the
 * unread outputs past this is refused with HOTFIRE_RESOURCE_EXHAUSTED until the caller reads. */
#define HOTFIRE_MAX_UNREAD_OUTPUTS 4000000
/* Alarm events received and not yet read: past this the oldest unread ones are dropped and
 * counted (hotfire_summary.events_dropped); the server keeps every event of the run (`hotfire
 * sessions export`). */
#define HOTFIRE_MAX_UNREAD_EVENTS 100000
#define HOTFIRE_NAME_BYTES 128                  /* hotfire_event's name fields, NUL included */

/* Layout of the values matrix of hotfire_session_send: n_samples x n_channels doubles. */
typedef enum hotfire_layout {
  /* values[i * n_channels + c]: sample by sample (C and .NET double[,] arrays, LabVIEW 2D arrays
   * with one row per sample). */
  HOTFIRE_ROW_MAJOR = 0,
  /* values[c * n_samples + i]: channel after channel (MATLAB and Fortran matrices with one row per
   * sample, or the channels' arrays one after another). */
  HOTFIRE_COLUMN_MAJOR = 1
} hotfire_layout;

/* hotfire_output.flags bits. */
#define HOTFIRE_FLAG_S1 1u             /* S1 > threshold_factor * delta: residual persistently high */
#define HOTFIRE_FLAG_S2 2u             /* S2 > threshold_factor * delta: residual persistently low */
#define HOTFIRE_FLAG_DELTA_AT_FLOOR 4u /* delta was raised to its configured floor */

/* hotfire_output.state: whether the detector was watching on that sample. Only
 * HOTFIRE_STATE_MONITORING can raise a flag. */
typedef enum hotfire_detector_state {
  HOTFIRE_STATE_WARMING_UP = 0,
  HOTFIRE_STATE_CALIBRATING = 1,
  HOTFIRE_STATE_MONITORING = 2,
  HOTFIRE_STATE_DISARMED = 3,
  HOTFIRE_STATE_INPUT_INVALID = 4
} hotfire_detector_state;

/* hotfire_output.input_fault: why a sample's inputs were unusable (HOTFIRE_STATE_INPUT_INVALID). */
typedef enum hotfire_input_fault {
  HOTFIRE_INPUT_FAULT_NONE = 0,
  HOTFIRE_INPUT_FAULT_NOT_FINITE = 1,
  HOTFIRE_INPUT_FAULT_NEGATIVE_PRESSURE_DROP = 2,
  HOTFIRE_INPUT_FAULT_NON_POSITIVE_FLOW = 3,
  HOTFIRE_INPUT_FAULT_TIME_NOT_INCREASING = 4
} hotfire_input_fault;

/* One detector's output for one sample (72 bytes, no padding). Doubles are NaN where they do not
 * apply (residual and delta during warm-up; estimate, nis, covariance per detector kind). */
typedef struct hotfire_output {
  double residual;   /* r(t), in the detector's residual unit */
  double delta;      /* the CUSUM threshold delta(t) */
  double s1;         /* CUSUM sums, Eq. (7) of Iannetti et al. */
  double s2;
  double estimate;   /* c_hat (RLS), predicted outlet pressure (EKF), reference (signal), value (redline) */
  double nis;        /* EKF normalised innovation squared */
  double covariance; /* RLS covariance of c_hat, EKF variance */
  uint32_t flags;    /* HOTFIRE_FLAG_* bits */
  int32_t state;     /* hotfire_detector_state */
  int32_t input_fault; /* hotfire_input_fault */
  int32_t reserved;  /* 0 */
} hotfire_output;

typedef enum hotfire_event_kind {
  HOTFIRE_EVENT_RAISED = 1,      /* an alarm episode starts */
  HOTFIRE_EVENT_CLEARED = 2,     /* it ends (also when the session is closed with it open) */
  HOTFIRE_EVENT_ACKNOWLEDGED = 3 /* an operator acknowledged it */
} hotfire_event_kind;

/* An alarm event (344 bytes, no padding). Names longer than HOTFIRE_NAME_BYTES - 1 bytes are cut
 * (always NUL-terminated). */
typedef struct hotfire_event {
  uint64_t id;              /* per session, from 1, increasing */
  uint64_t episode_event_id; /* CLEARED, ACKNOWLEDGED: the id of the episode's RAISED event */
  int32_t kind;             /* hotfire_event_kind */
  int32_t detector;         /* the detector's index in the configuration */
  int32_t direction;        /* 1: S1 (residual high), 2: S2 (residual low) */
  int32_t reserved;         /* 0 */
  int64_t start_ns;         /* first flagged sample of the episode */
  int64_t end_ns;           /* CLEARED: last flagged sample; otherwise start_ns */
  int64_t t_ns;             /* time of the sample that decided the event */
  char detector_name[HOTFIRE_NAME_BYTES];
  char flag[HOTFIRE_NAME_BYTES]; /* the flag's physical name, e.g. "p_out_below_model" */
  int64_t reserved2[4];     /* 0 */
} hotfire_event;

/* The run's counts when its session is closed (hotfire_session_close). */
typedef struct hotfire_summary {
  int64_t samples_processed;  /* stepped through the detectors */
  int64_t samples_rejected;   /* of batches the server rejected (lost) */
  int64_t batches_processed;
  int64_t batches_rejected;
  int64_t alarms_raised;
  int64_t alarms_acknowledged;
  int64_t invalid_input_samples; /* detector-samples in HOTFIRE_STATE_INPUT_INVALID */
  int64_t first_t_ns;         /* first and last processed sample times */
  int64_t last_t_ns;
  int64_t events;             /* events of the whole run, as the server counts them */
  int64_t events_dropped;     /* unread events dropped past HOTFIRE_MAX_UNREAD_EVENTS */
  int64_t reconnects;         /* times the stream broke and was resumed */
  int64_t reserved[4];        /* 0 */
} hotfire_summary;

typedef struct hotfire_client hotfire_client;
typedef struct hotfire_session hotfire_session;

/* HOTFIRE_C_API_VERSION of the library loaded, and its build's version text ("0.1.0 (...)"). */
HOTFIRE_C_EXPORT int32_t hotfire_c_api_version(void);
HOTFIRE_C_EXPORT const char* hotfire_build_version(void);

/* The calling thread's message for the last call that failed ("" when it succeeded). Valid until
 * the thread's next call into the library. Never NULL. */
HOTFIRE_C_EXPORT const char* hotfire_last_error(void);
/* "OK", "INVALID_ARGUMENT", ...; "UNKNOWN_STATUS" for a value outside the enum. Never NULL. */
HOTFIRE_C_EXPORT const char* hotfire_status_name(int32_t status);
/* "warming_up", "monitoring", ... as `hotfire detect` writes them in outputs.csv; "unknown". */
HOTFIRE_C_EXPORT const char* hotfire_state_name(int32_t state);
/* "none", "not_finite", ... as in outputs.csv; "unknown". */
HOTFIRE_C_EXPORT const char* hotfire_input_fault_name(int32_t input_fault);

/* Connects to hotfired at `target` ("host:port"). `token`: the tenant writer's token (NULL or ""
 * to read the environment variable HOTFIRE_TOKEN). `tls_ca_file`: a PEM file to verify the server
 * with TLS; NULL or "" for plaintext, which the server accepts with a token only on loopback.
 * `call_timeout_s`: deadline of each unary call (create, close); `give_up_s`: how long the client
 * keeps retrying while the server cannot be reached, for calls and for the stream; 0 for the
 * defaults (10 s, 300 s). Checks the arguments and reads the CA file; does not connect yet (the
 * first call does), so an unreachable server shows at hotfire_session_open. */
HOTFIRE_C_EXPORT hotfire_status hotfire_connect(const char* target, const char* token, const char* tls_ca_file,
                                                double call_timeout_s, double give_up_s, hotfire_client** out);
/* NULL is allowed. Sessions opened through the client stay usable. */
HOTFIRE_C_EXPORT void hotfire_client_free(hotfire_client* client);

/* Opens the run's session: creates it with the run configuration (`config_json`: the JSON text of
 * a run configuration as `hotfire detect --config` reads it, docs/configuration.md), or finds it
 * again if `run_id` already has one with the same configuration, then attaches its stream.
 * `run_id`: [A-Za-z0-9_.:-], at most 128 characters. `keep_outputs`: 1 to receive every sample's
 * outputs (hotfire_session_read_outputs), 0 for alarm events only (less traffic). A session that
 * already holds samples is refused (HOTFIRE_FAILED_PRECONDITION, naming it): a run is streamed
 * once; use another run id. */
HOTFIRE_C_EXPORT hotfire_status hotfire_session_open(hotfire_client* client, const char* run_id,
                                                     const char* config_json, int32_t keep_outputs,
                                                     hotfire_session** out);

/* hotfire_session_open, keeping the run (docs/c-api.md, "Keep the run"): the library holds every
 * sample sent since T0 (at most `keep_max_mb` MiB, counted as 8 bytes a time and a value; a send
 * past it is HOTFIRE_RESOURCE_EXHAUSTED, nothing of that batch sent), so that when the session is
 * lost (its instance died and another answered, or it restarted without --data_dir) or its
 * instance stays unreachable for `move_after_s` seconds, the run is re-created on the next server
 * (the client's target first, then `other_targets`: comma-separated "host:port", NULL or "" for
 * none; with none, a proxy routing by run picks a live instance), every kept sample sent again,
 * and the stream goes on. What the reads return stays exactly once: outputs already read are not
 * repeated, alarm events already delivered (same detector, direction, start) are suppressed.
 * keep_max_mb in (0, 1048576]; move_after_s in (0, 3600]; at most 10 moves. */
HOTFIRE_C_EXPORT hotfire_status hotfire_session_open_kept(hotfire_client* client, const char* run_id,
                                                          const char* config_json, int32_t keep_outputs,
                                                          const char* other_targets, double keep_max_mb,
                                                          double move_after_s, hotfire_session** out);
/* How many times a kept run moved to another server (0 for a session opened without keep).
 * hotfire_session_id stays the run's first session's id. */
HOTFIRE_C_EXPORT int32_t hotfire_session_moves(const hotfire_session* session);

/* The session's id (opaque text), its channels in the configuration's order (the order of the
 * values' channels in hotfire_session_send) and its detectors in configuration order (the order
 * of each sample's outputs). Names: NULL for an index out of range. */
HOTFIRE_C_EXPORT const char* hotfire_session_id(const hotfire_session* session);
HOTFIRE_C_EXPORT int32_t hotfire_session_channel_count(const hotfire_session* session);
HOTFIRE_C_EXPORT const char* hotfire_session_channel_name(const hotfire_session* session, int32_t channel);
HOTFIRE_C_EXPORT int32_t hotfire_session_detector_count(const hotfire_session* session);
HOTFIRE_C_EXPORT const char* hotfire_session_detector_name(const hotfire_session* session, int32_t detector);
/* The physical name of a detector's flag: which = 1 for S1, 2 for S2 ("p_out_below_model"). */
HOTFIRE_C_EXPORT const char* hotfire_session_flag_name(const hotfire_session* session, int32_t detector,
                                                       int32_t which);

/* Sends n_samples samples: t_ns[n_samples] and the values matrix (n_samples x n_channels, in
 * `layout`), whose channels are the session's, in hotfire_session_channel_name's order;
 * n_channels must be hotfire_session_channel_count. 1 <= n_samples <= HOTFIRE_MAX_BATCH_SAMPLES
 * and the server's limit. The data are copied; the call returns once the batch is queued, and
 * blocks while too many samples are unacknowledged (the server's flow control reaching the
 * caller). NaN values are allowed (the detectors count them as invalid input). `first_sequence`
 * (may be NULL) receives the sequence number of the batch's first sample (0 for the run's first).
 * HOTFIRE_RESOURCE_EXHAUSTED when the outputs of the samples sent and not yet read could exceed
 * HOTFIRE_MAX_UNREAD_OUTPUTS: read some, then send again (nothing of this batch was sent). */
HOTFIRE_C_EXPORT hotfire_status hotfire_session_send(hotfire_session* session, const int64_t* t_ns,
                                                     int64_t n_samples, const double* values, int32_t n_channels,
                                                     int32_t layout, int64_t* first_sequence);

/* Copies up to max_samples samples' outputs, oldest first, into t_ns[max_samples] and
 * outputs[max_samples * detectors] (row-major: outputs[i * detectors + d] for sample i, detector
 * d; outputs_capacity is the array's length in hotfire_output elements and must be at least
 * max_samples * detectors). Waits up to timeout_ms (0: not at all; at most 600000) for at least
 * one sample; *samples_read is 0 if none came. `first_sequence` (may be NULL) receives the
 * sequence number of the first sample copied. With keep_outputs = 0: FAILED_PRECONDITION. */
HOTFIRE_C_EXPORT hotfire_status hotfire_session_read_outputs(hotfire_session* session, int64_t* t_ns,
                                                             int64_t max_samples, hotfire_output* outputs,
                                                             int64_t outputs_capacity, int32_t timeout_ms,
                                                             int64_t* samples_read, int64_t* first_sequence);

/* Copies up to `capacity` alarm events, oldest first, into events[capacity]. Waits up to
 * timeout_ms (0: not at all; at most 600000) for at least one. After hotfire_session_close this
 * returns the events the close produced as well (episodes it ended). */
HOTFIRE_C_EXPORT hotfire_status hotfire_session_read_events(hotfire_session* session, hotfire_event* events,
                                                            int64_t capacity, int32_t timeout_ms,
                                                            int64_t* events_read);

/* Waits until every sample sent is processed (through reconnects), ends the stream, closes the
 * session on the server (its open episodes end: CLEARED events, readable with
 * hotfire_session_read_events) with `reason` (NULL or text, recorded) and fills *summary (may be
 * NULL). Outputs and events not read yet stay readable. Idempotent: a second call returns the
 * same summary. */
HOTFIRE_C_EXPORT hotfire_status hotfire_session_close(hotfire_session* session, const char* reason,
                                                      hotfire_summary* summary);
/* Frees the handle. A session not closed is left open on the server (its stream ends; another
 * client may attach to it, and the server expires it after its idle timeout). NULL is allowed. */
HOTFIRE_C_EXPORT void hotfire_session_free(hotfire_session* session);

#ifdef __cplusplus
}
#endif

#endif /* HOTFIRE_HOTFIRE_C_H_ */
