#include "hotfire/client/connection.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

namespace hotfire::client {
namespace {

TEST(FromGrpcTest, KeepsTheCodeAndTheMessage) {
  EXPECT_TRUE(FromGrpc(grpc::Status::OK).ok());
  const struct {
    grpc::StatusCode grpc;
    absl::StatusCode absl;
  } cases[] = {
      {grpc::StatusCode::CANCELLED, absl::StatusCode::kCancelled},
      {grpc::StatusCode::INVALID_ARGUMENT, absl::StatusCode::kInvalidArgument},
      {grpc::StatusCode::NOT_FOUND, absl::StatusCode::kNotFound},
      {grpc::StatusCode::ALREADY_EXISTS, absl::StatusCode::kAlreadyExists},
      {grpc::StatusCode::PERMISSION_DENIED, absl::StatusCode::kPermissionDenied},
      {grpc::StatusCode::RESOURCE_EXHAUSTED, absl::StatusCode::kResourceExhausted},
      {grpc::StatusCode::FAILED_PRECONDITION, absl::StatusCode::kFailedPrecondition},
      {grpc::StatusCode::ABORTED, absl::StatusCode::kAborted},
      {grpc::StatusCode::OUT_OF_RANGE, absl::StatusCode::kOutOfRange},
      {grpc::StatusCode::UNAVAILABLE, absl::StatusCode::kUnavailable},
      {grpc::StatusCode::DATA_LOSS, absl::StatusCode::kDataLoss},
      {grpc::StatusCode::UNAUTHENTICATED, absl::StatusCode::kUnauthenticated},
  };
  for (const auto& c : cases) {
    const absl::Status s = FromGrpc(grpc::Status(c.grpc, "session s-1 not found"));
    EXPECT_EQ(s.code(), c.absl);
    EXPECT_EQ(s.message(), "session s-1 not found");
  }
}

TEST(MakeChannelTest, PlaintextChannelNeedsOnlyATarget) {
  ConnectionOptions options;
  options.target = "127.0.0.1:1";
  EXPECT_TRUE(MakeChannel(options).ok());
  options.target = "";
  const absl::Status s = MakeChannel(options).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "target: must not be empty");
}

TEST(MakeChannelTest, ACertificateWithoutItsKeyOrWithoutACaIsInvalidArgument) {
  ConnectionOptions options;
  options.tls_cert_file = "client.pem";
  EXPECT_EQ(MakeChannel(options).status().code(), absl::StatusCode::kInvalidArgument);
  options.tls_key_file = "client.key";
  const absl::Status s = MakeChannel(options).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("tls_ca_file"), absl::string_view::npos) << s;
  options = ConnectionOptions();
  options.tls_server_name = "hotfire.bench";
  EXPECT_EQ(MakeChannel(options).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(MakeChannelTest, AMissingCaFileIsNotFoundNamingTheOption) {
  ConnectionOptions options;
  options.tls_ca_file = "/nonexistent/hotfire-ca.pem";
  const absl::Status s = MakeChannel(options).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound);
  EXPECT_NE(s.message().find("tls_ca_file"), absl::string_view::npos) << s;
  EXPECT_NE(s.message().find("/nonexistent/hotfire-ca.pem"), absl::string_view::npos) << s;
}

TEST(MakeChannelTest, AnEmptyCaFileIsInvalidArgument) {
  const std::filesystem::path ca = std::filesystem::temp_directory_path() / ("hotfire_empty_ca_" + std::to_string(::getpid()));
  std::ofstream(ca).flush();
  ConnectionOptions options;
  options.tls_ca_file = ca.string();
  const absl::Status s = MakeChannel(options).status();
  std::filesystem::remove(ca);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("is empty"), absl::string_view::npos) << s;
}

TEST(MakeChannelTest, NonPositiveDurationsAreInvalidArgumentNamingTheField) {
  ConnectionOptions options;
  options.keepalive_time = absl::ZeroDuration();
  const absl::Status s = MakeChannel(options).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("keepalive_time: must be > 0"), absl::string_view::npos) << s;
  options = ConnectionOptions();
  options.call_timeout = absl::Seconds(-1);
  EXPECT_NE(MakeChannel(options).status().message().find("call_timeout"), absl::string_view::npos);
}

TEST(NewContextTest, ADeadlineIsSetOnlyForAFiniteTimeout) {
  ConnectionOptions options;
  options.token = "secret";
  const auto before = std::chrono::system_clock::now();
  auto unary = NewContext(options, absl::Seconds(10));
  EXPECT_GE(unary->deadline(), before + std::chrono::seconds(9));
  EXPECT_LE(unary->deadline(), std::chrono::system_clock::now() + std::chrono::seconds(11));
  auto stream = NewContext(options);
  EXPECT_EQ(stream->deadline(), std::chrono::system_clock::time_point::max());
}

}  // namespace
}  // namespace hotfire::client
