// SessionLimits: the bounds of everything a client controls about one session, and the
// session-wide settings of the server. Plain struct; the defaults are the server's defaults
// (hotfired flags override them; a tenant's quotas may lower the per-tenant ones).
#ifndef HOTFIRE_SERVER_SESSION_LIMITS_H_
#define HOTFIRE_SERVER_SESSION_LIMITS_H_

#include <cstddef>
#include <cstdint>

#include "absl/time/time.h"

namespace hotfire::server {

struct SessionLimits {
  int32_t max_batch_samples = 10'000;        // samples in one SampleBatch
  int32_t max_channels = 64;                 // channels in a run
  int32_t max_detectors = 32;                // detectors in a run (tenant quota may lower it)
  int64_t max_theta_samples = 200'000;       // any window (theta, reference, guard...), samples
  int32_t max_string_length = 256;           // names, labels, "by", reasons
  int32_t max_description_length = 4096;     // descriptions, notes
  int32_t max_run_id_length = 128;
  int32_t max_arming_commands = 1'000;       // in the configuration
  // Per session: outputs and inputs kept for resume and watch history. About 180 bytes a sample
  // with 2 detectors (docs/service-performance.md): 10 s at 1 kHz is about 2 MiB a session.
  int64_t replay_buffer_samples = 10'000;
  int64_t max_events_per_session = 100'000;  // alarm events kept (and replayable)
  // Arms and acknowledgements from the stream, kept for the export. With max_arming_commands it
  // stays within RunMonitor::kMaxArmingCommands (10 000), so an exported effective
  // configuration (its arming commands plus the live arms) is always one the engine accepts.
  int64_t max_controls_per_session = 9'000;
  int32_t max_watchers_per_session = 8;
  double max_watch_points_per_second = 1'000;
  int32_t max_samples_per_output_message = 4'096;  // Outputs split so messages stay small
  // The most work one step of a batch does (Session::StartBatch / ContinueBatch), in detector
  // steps (one detector stepping one sample, ~50 ns here): a batch is stepped in slices of
  // max(1, slice_detector_steps / detectors) samples, so a stream's reaction holds its thread
  // for about a millisecond at most (4 096 samples with 4 detectors), whatever the batch.
  int64_t slice_detector_steps = 16'384;
  size_t watch_queue_decimate = 64;          // a watcher's queued messages before decimating it
  size_t watch_queue_drop = 256;             // ... before dropping it
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SESSION_LIMITS_H_
