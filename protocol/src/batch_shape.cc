#include "hotfire/protocol/batch_shape.h"

#include <algorithm>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace hotfire::protocol {
namespace {

// A column's channel that is no channel of the session is the client's bytes: bounded in the
// message (a session's own names are bounded when the session is created).
constexpr size_t kMaxShownName = 256;

std::string Shown(const std::string& name) {
  if (name.size() <= kMaxShownName) return name;
  return absl::StrCat(absl::string_view(name).substr(0, kMaxShownName), "...");
}

BatchProblem Problem(v1::BatchRejected::Reason reason, std::string message) { return {reason, std::move(message)}; }

}  // namespace

absl::StatusOr<BatchShape> BatchShape::Create(std::vector<std::string> channels, int32_t max_batch_samples) {
  if (max_batch_samples < 0) {
    return absl::InvalidArgumentError(absl::StrCat("max_batch_samples: must be >= 0, got ", max_batch_samples));
  }
  absl::flat_hash_map<std::string, int> index;
  for (size_t c = 0; c < channels.size(); ++c) {
    if (channels[c].empty()) return absl::InvalidArgumentError(absl::StrCat("channels[", c, "]: empty name"));
    const auto [it, inserted] = index.emplace(channels[c], static_cast<int>(c));
    if (!inserted) {
      return absl::InvalidArgumentError(
          absl::StrCat("channels[", c, "]: '", channels[c], "' is also channels[", it->second, "]"));
    }
  }
  return BatchShape(std::move(channels), std::move(index), max_batch_samples);
}

BatchShape::BatchShape(std::vector<std::string> channels, absl::flat_hash_map<std::string, int> index,
                       int32_t max_batch_samples)
    : channels_(std::move(channels)), index_(std::move(index)), max_batch_samples_(max_batch_samples) {}

std::optional<BatchProblem> BatchShape::CheckSize(const v1::SampleBatch& batch) const {
  const int n = batch.t_ns_size();
  if (n == 0) return Problem(v1::BatchRejected::REASON_EMPTY, "batch: no samples (t_ns is empty)");
  if (max_batch_samples_ > 0 && n > max_batch_samples_) {
    return Problem(v1::BatchRejected::REASON_TOO_LARGE,
                   absl::StrCat("batch: ", n, " samples exceeds the limit of ", max_batch_samples_,
                                " (max_batch_samples)"));
  }
  return std::nullopt;
}

std::optional<BatchProblem> BatchShape::CheckColumns(const v1::SampleBatch& batch,
                                                     std::span<int> column_of_channel) const {
  std::fill(column_of_channel.begin(), column_of_channel.end(), -1);
  const int n = batch.t_ns_size();
  for (int j = 0; j < batch.columns_size(); ++j) {
    const v1::Column& column = batch.columns(j);
    const auto it = index_.find(column.channel());
    if (it == index_.end()) {
      return Problem(v1::BatchRejected::REASON_UNKNOWN_CHANNEL,
                     absl::StrCat("columns[", j, "]: '", Shown(column.channel()), "' is not a channel of the run"));
    }
    if (column_of_channel[it->second] >= 0) {
      return Problem(v1::BatchRejected::REASON_DUPLICATE_CHANNEL,
                     absl::StrCat("columns[", j, "]: channel '", column.channel(), "' already in columns[",
                                  column_of_channel[it->second], "]"));
    }
    if (column.values_size() != n) {
      return Problem(v1::BatchRejected::REASON_RAGGED, absl::StrCat("columns[", j, "] ('", column.channel(),
                                                                    "'): ", column.values_size(), " values, t_ns has ", n));
    }
    column_of_channel[it->second] = j;
  }
  for (int c = 0; c < channel_count(); ++c) {
    if (column_of_channel[c] < 0) {
      return Problem(v1::BatchRejected::REASON_MISSING_CHANNEL,
                     absl::StrCat("channel '", channels_[c], "' (channels[", c, "]) has no column"));
    }
  }
  return std::nullopt;
}

std::optional<BatchProblem> BatchShape::Check(const v1::SampleBatch& batch, std::span<int> column_of_channel) const {
  if (std::optional<BatchProblem> problem = CheckSize(batch)) return problem;
  return CheckColumns(batch, column_of_channel);
}

}  // namespace hotfire::protocol
