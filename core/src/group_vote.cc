#include "hotfire/group_vote.h"

#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {

absl::StatusOr<GroupVote> GroupVote::Create(const GroupConfig& config, std::span<const std::string> earlier,
                                            std::string_view field) {
  const std::string path(field);
  if (config.members.empty()) return absl::InvalidArgumentError(path + ".members: a group needs at least one member");
  std::vector<int> members;
  for (size_t i = 0; i < config.members.size(); ++i) {
    const std::string member_field = absl::StrCat(path, ".members[", i, "]");
    int found = -1;
    for (size_t d = 0; d < earlier.size(); ++d) {
      if (earlier[d] == config.members[i]) found = static_cast<int>(d);
    }
    if (found < 0) {
      return absl::InvalidArgumentError(absl::StrCat(member_field, ": no detector named '", config.members[i],
                                                     "' before this one (a group sees only earlier detectors)"));
    }
    for (size_t j = 0; j < i; ++j) {
      if (config.members[j] == config.members[i]) {
        return absl::InvalidArgumentError(
            absl::StrCat(member_field, ": '", config.members[i], "' is already members[", j, "]"));
      }
    }
    members.push_back(found);
  }
  if (config.k < 1 || static_cast<size_t>(config.k) > members.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".k: must be in [1, ", members.size(), "] (the number of members), got ", config.k));
  }
  if (config.coincidence_samples < 1 || config.coincidence_samples > kMaxCoincidenceSamples) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".coincidence_samples: must be in [1, ",
                                                   kMaxCoincidenceSamples, "], got ", config.coincidence_samples));
  }
  return GroupVote(std::move(members), config.k, config.coincidence_samples);
}

GroupStep GroupVote::Step(std::span<const DetectorOutput> outputs) {
  GroupStep step;
  const DetectorOutput* blind = nullptr;  // the first member not monitoring
  for (size_t i = 0; i < members_.size(); ++i) {
    const DetectorOutput& out = outputs[static_cast<size_t>(members_[i])];
    if (out.flag_s1 || out.flag_s2) {
      since_flag_[i] = 0;
    } else if (since_flag_[i] < coincidence_) {
      ++since_flag_[i];
    }
    // since 0: flagged now; since j < coincidence: flagged j samples ago, inside the window.
    if (since_flag_[i] < coincidence_) ++step.count;
    if (out.state != DetectorState::kMonitoring && blind == nullptr) blind = &out;
  }
  step.flagged = step.count >= k_;
  if (!step.flagged && blind != nullptr) {
    step.state = blind->state;
    step.input_fault = blind->input_fault;
  }
  return step;
}

}  // namespace hotfire
