// Workload: what every load-generator session sends. The reference run's channels and its two
// first detectors (rls_c: RLS estimate of c, Eq. (3)-(5) of the paper; ekf_p_out: the EKF on the
// outlet pressure, Eq. (6)), both with the adaptive delta of Eq. (8)-(11) and the CUSUM of
// Eq. (7), armed throughout (the reference run's arming schedule is dropped: it disarms the
// detectors outside the 5.5-56 s firing, and a looped recording would run disarmed for ever).
//
// Samples: the fault-free steady part of the reference recording, [steady_from_s, steady_to_s)
// (the start-up transient ends at 5.5 s, the labelled leak starts at 37 s), played forwards then
// backwards and again, so that the loop has no jump a detector would flag; sample s has time
// s * period on the run's clock. Optionally a pulsed step fault on p_out (for the alarm latency).
//
// Immutable after Load: thread-safe to read from every stream.
#ifndef HOTFIRE_BENCH_LOADGEN_WORKLOAD_H_
#define HOTFIRE_BENCH_LOADGEN_WORKLOAD_H_

#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/util/json_util.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::bench {

// A pulsed step on p_out: `offset_pa` added to samples s >= start with
// (s - start) mod period < on. Zero period: no fault.
struct PulseFault {
  int64_t start = 0;
  int64_t period = 0;
  int64_t on = 0;
  double offset_pa = 0;
  bool Active(int64_t s) const { return period > 0 && s >= start && (s - start) % period < on; }
};

class Workload {
 public:
  static absl::StatusOr<Workload> Load(const std::string& recording_path, const std::string& config_path,
                                       double steady_from_s, double steady_to_s) {
    absl::StatusOr<Recording> recording = formats::ReadRecordingCsv(recording_path);
    if (!recording.ok()) return recording.status();
    std::ifstream in(config_path);
    if (!in) return absl::NotFoundError(absl::StrCat("cannot read ", config_path));
    const std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    Workload w;
    google::protobuf::util::JsonParseOptions options;
    if (auto s = google::protobuf::util::JsonStringToMessage(json, &w.config_, options); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(config_path, ": ", s.ToString()));
    }
    if (w.config_.detectors_size() < 2) {
      return absl::InvalidArgumentError(absl::StrCat(config_path, ": needs at least 2 detectors"));
    }
    while (w.config_.detectors_size() > 2) w.config_.mutable_detectors()->RemoveLast();
    w.config_.clear_arming();
    w.config_.clear_run_id();
    const double rate = w.config_.has_sample_rate_hz() ? w.config_.sample_rate_hz() : 1000.0;
    w.period_ns_ = static_cast<int64_t>(1e9 / rate + 0.5);

    const std::vector<int64_t>& t = recording->time_ns;
    const int64_t from_ns = static_cast<int64_t>(steady_from_s * 1e9), to_ns = static_cast<int64_t>(steady_to_s * 1e9);
    std::vector<size_t> rows;
    for (size_t i = 0; i < t.size(); ++i) {
      if (t[i] >= from_ns && t[i] < to_ns) rows.push_back(i);
    }
    if (rows.size() < 2) {
      return absl::InvalidArgumentError(absl::StrCat("no samples in [", steady_from_s, ", ", steady_to_s, ") s"));
    }
    // Forwards, then backwards without repeating either end: continuous at both turns.
    std::vector<size_t> loop = rows;
    for (size_t k = rows.size() - 2; k >= 1; --k) loop.push_back(rows[k]);
    w.channels_ = recording->channel_names;
    w.columns_.assign(w.channels_.size(), {});
    for (size_t c = 0; c < w.channels_.size(); ++c) {
      w.columns_[c].reserve(loop.size());
      for (size_t i : loop) w.columns_[c].push_back(recording->columns[c][i]);
      if (w.channels_[c] == "p_out") w.p_out_ = static_cast<int>(c);
    }
    if (w.p_out_ < 0) return absl::InvalidArgumentError(absl::StrCat(recording_path, ": no p_out channel"));
    return w;
  }

  const v1::RunConfig& config() const { return config_; }
  int64_t period_ns() const { return period_ns_; }
  int64_t loop_samples() const { return static_cast<int64_t>(columns_[0].size()); }

  // Fills `batch` with samples [first, first + n), reusing its arrays' memory.
  void Fill(int64_t first, int n, const PulseFault& fault, v1::SampleBatch* batch) const {
    batch->set_first_sequence(first);
    auto* t = batch->mutable_t_ns();
    t->Clear();
    t->Reserve(n);
    for (int i = 0; i < n; ++i) t->AddAlreadyReserved((first + i) * period_ns_);
    while (batch->columns_size() < static_cast<int>(channels_.size())) {
      batch->add_columns()->set_channel(channels_[batch->columns_size() - 1]);
    }
    const int64_t length = loop_samples();
    for (size_t c = 0; c < channels_.size(); ++c) {
      auto* values = batch->mutable_columns(static_cast<int>(c))->mutable_values();
      values->Clear();
      values->Reserve(n);
      const std::vector<double>& column = columns_[c];
      for (int i = 0; i < n; ++i) {
        const int64_t s = first + i;
        double v = column[static_cast<size_t>(s % length)];
        if (static_cast<int>(c) == p_out_ && fault.Active(s)) v += fault.offset_pa;
        values->AddAlreadyReserved(v);
      }
    }
  }

 private:
  v1::RunConfig config_;
  int64_t period_ns_ = 1'000'000;
  std::vector<std::string> channels_;
  std::vector<std::vector<double>> columns_;
  int p_out_ = -1;
};

}  // namespace hotfire::bench

#endif  // HOTFIRE_BENCH_LOADGEN_WORKLOAD_H_
