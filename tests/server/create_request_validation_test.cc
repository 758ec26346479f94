#include "hotfire/server/create_request_validation.h"

#include <fstream>
#include <sstream>
#include <string>

#include "absl/status/status.h"
#include "google/protobuf/util/json_util.h"
#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

// The reference run (configs/reference_run.json): 4 detectors at 1 kHz, the first an RLS with a
// 500-sample reference window and a 500-sample theta.
v1::CreateSessionRequest ReferenceRequest() {
  std::ifstream in(std::string(HOTFIRE_SOURCE_DIR) + "/configs/reference_run.json");
  std::stringstream text;
  text << in.rdbuf();
  v1::CreateSessionRequest request;
  const auto status = google::protobuf::util::JsonStringToMessage(text.str(), request.mutable_config());
  EXPECT_TRUE(status.ok()) << status.ToString();
  request.mutable_config()->clear_run_id();
  request.set_run_id("hf-2026-12-22.a");
  request.mutable_record()->set_bench("bench-3");
  return request;
}

TEST(CreateRequestValidationTest, AcceptsTheReferenceRunAndGivesItTheRequestsRunId) {
  absl::StatusOr<RunConfig> config = ValidateCreateRequest(ReferenceRequest(), SessionLimits{});
  ASSERT_TRUE(config.ok()) << config.status();
  EXPECT_EQ(config->run_id, "hf-2026-12-22.a");
  EXPECT_EQ(config->detectors.size(), 4u);
}

TEST(CreateRequestValidationTest, NamesTheRunIdsProblem) {
  v1::CreateSessionRequest request = ReferenceRequest();
  request.set_run_id("");
  EXPECT_EQ(ValidateCreateRequest(request, SessionLimits{}).status(),
            absl::InvalidArgumentError("run_id: is required"));
  request.set_run_id("run 1");
  EXPECT_EQ(ValidateCreateRequest(request, SessionLimits{}).status(),
            absl::InvalidArgumentError("run_id: character 3 (0x20) is not allowed; run ids use [A-Za-z0-9_.:-]"));
  SessionLimits limits;
  limits.max_run_id_length = 4;
  request.set_run_id("run-1");
  EXPECT_EQ(ValidateCreateRequest(request, limits).status(),
            absl::InvalidArgumentError("run_id: 5 characters exceeds the limit of 4 (max_run_id_length)"));
  request = ReferenceRequest();
  request.mutable_config()->set_run_id("other");
  EXPECT_EQ(ValidateCreateRequest(request, SessionLimits{}).status(),
            absl::InvalidArgumentError("config.run_id: 'other' differs from run_id 'hf-2026-12-22.a'"));
}

TEST(CreateRequestValidationTest, BoundsStringsAsFormAndCountsAsQuotas) {
  v1::CreateSessionRequest request = ReferenceRequest();
  request.mutable_record()->set_bench(std::string(257, 'b'));
  EXPECT_EQ(ValidateCreateRequest(request, SessionLimits{}).status(),
            absl::InvalidArgumentError("record.bench: 257 characters exceeds the limit of 256 (max_string_length)"));
  request = ReferenceRequest();
  SessionLimits limits;
  limits.max_detectors = 3;
  EXPECT_EQ(ValidateCreateRequest(request, limits).status(),
            absl::ResourceExhaustedError("detectors: 4 exceeds the limit of 3 (max_detectors)"));
  limits = SessionLimits{};
  limits.max_channels = 1;
  EXPECT_EQ(ValidateCreateRequest(request, limits).status().code(), absl::StatusCode::kResourceExhausted);
}

TEST(CreateRequestValidationTest, NamesTheFirstWindowPastMaxThetaSamples) {
  SessionLimits limits;
  limits.max_theta_samples = 499;
  EXPECT_EQ(ValidateCreateRequest(ReferenceRequest(), limits).status(),
            absl::ResourceExhaustedError(
                "detectors[0].rls.reference.window: 500 samples exceeds the limit of 499 (max_theta_samples)"));
}

TEST(CreateRequestValidationTest, CheckStringLengthCountsBytes) {
  EXPECT_TRUE(CheckStringLength("abcd", 4, "acknowledge.by", "max_string_length").ok());
  EXPECT_EQ(CheckStringLength("abcde", 4, "acknowledge.by", "max_string_length"),
            absl::InvalidArgumentError("acknowledge.by: 5 characters exceeds the limit of 4 (max_string_length)"));
}

}  // namespace
}  // namespace hotfire::server
