// A group detector's decision rule: k-of-n over the flags of detectors defined earlier in the
// run, within a coincidence window (GroupConfig). OR is 1-of-n.
//
// Per sample, for each member m: m counts as flagged if it had a flag up (either direction) on
// one of the last coincidence_samples samples the run stepped, this one included. The group's
// count is the number of members that count; its flag is count >= k.
// Its state says whether the vote can be trusted: monitoring when every member is monitoring, or
// when the count already reaches k (a decision made by the members that watch); otherwise the
// state of the first member that is not monitoring, so a group never reads "no fault" while a
// member is blind. A member's invalid input is reported as the group's kInputInvalid (the group
// then raises no flag and its episodes neither extend nor end, as for any detector).
//
// Value type; Step touches only *this and never allocates (the member table is sized in Create).
// Not thread-safe.
#ifndef HOTFIRE_GROUP_VOTE_H_
#define HOTFIRE_GROUP_VOTE_H_

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/detector_output.h"
#include "hotfire/residual_generator.h"
#include "hotfire/run_config.h"

namespace hotfire {

struct GroupStep {
  int count = 0;  // members counting as flagged
  bool flagged = false;
  DetectorState state = DetectorState::kMonitoring;
  InputFault input_fault = InputFault::kNone;  // of the first member with invalid input, if that decides the state
};

class GroupVote {
 public:
  static constexpr int64_t kMaxCoincidenceSamples = 10'000'000;

  // `earlier`: the names of detectors[0 .. index-1] of the run. Errors name the field
  // ("detectors[4].group.members[1]: no detector named 'x' before this one (groups see only
  // earlier detectors)").
  static absl::StatusOr<GroupVote> Create(const GroupConfig& config, std::span<const std::string> earlier,
                                          std::string_view field);

  // `outputs`: this sample's outputs of the run's detectors, at least up to the highest member.
  GroupStep Step(std::span<const DetectorOutput> outputs);

  FlagNames flag_names() const { return {"members_flagged", "none"}; }
  int k() const { return k_; }
  const std::vector<int>& members() const { return members_; }

 private:
  GroupVote(std::vector<int> members, int k, int64_t coincidence)
      : members_(std::move(members)), since_flag_(members_.size(), coincidence), k_(k), coincidence_(coincidence) {}

  std::vector<int> members_;         // detector indices
  std::vector<int64_t> since_flag_;  // samples since the member's last flag (saturates at coincidence_)
  int k_;
  int64_t coincidence_;
};

}  // namespace hotfire

#endif  // HOTFIRE_GROUP_VOTE_H_
