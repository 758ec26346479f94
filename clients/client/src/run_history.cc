#include "hotfire/client/run_history.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace hotfire::client {
namespace {

std::string Mib(int64_t bytes) { return absl::StrFormat("%.1f MiB", static_cast<double>(bytes) / (1 << 20)); }

}  // namespace

void RunHistory::Release() {
  std::vector<v1::SampleBatch>().swap(batches_);
  std::vector<Arming>().swap(armings_);
  bytes_ = 0;
  samples_ = 0;
}

absl::StatusOr<RunHistory> RunHistory::Create(int64_t max_bytes) {
  if (max_bytes < 1) return absl::InvalidArgumentError(absl::StrCat("max_bytes: must be >= 1, got ", max_bytes));
  return RunHistory(max_bytes);
}

int64_t RunHistory::BytesOf(const v1::SampleBatch& batch) {
  int64_t values = batch.t_ns_size();
  for (const v1::Column& column : batch.columns()) values += column.values_size();
  return 8 * values;
}

absl::Status RunHistory::CheckRoom(const v1::SampleBatch& batch) const {
  const int64_t adding = BytesOf(batch);
  if (bytes_ + adding <= max_bytes_) return absl::OkStatus();
  return absl::ResourceExhaustedError(absl::StrCat(
      "keep the run: the batch at sequence ", batch.first_sequence(), " (", batch.t_ns_size(),
      " samples) would take the samples kept since T0 to ", Mib(bytes_ + adding), ", over the limit of ",
      Mib(max_bytes_), " (", samples_, " samples kept); it was not sent. Raise the limit (--keep_run_max_mb) "
      "for runs this long, or stream without keeping the run"));
}

absl::Status RunHistory::Append(v1::SampleBatch batch) {
  if (absl::Status room = CheckRoom(batch); !room.ok()) return room;
  bytes_ += BytesOf(batch);
  samples_ += batch.t_ns_size();
  batches_.push_back(std::move(batch));
  return absl::OkStatus();
}

void RunHistory::AddArming(int64_t position, std::string detector, bool armed) {
  armings_.push_back(Arming{position, std::move(detector), armed});
}

}  // namespace hotfire::client
