// client_consumer: the smallest bench-side program on the installed Hotfire client. It connects
// to hotfired, creates a session for a run configuration, streams the first SAMPLES samples of a
// CSV recording, prints every detector's output for every sample as it comes back, and closes
// the session.
//
//   HOTFIRE_TOKEN=<writer token> client_consumer TARGET CONFIG.json RECORDING.csv SAMPLES RUN_ID
//
// Output (standard output), one line per sample and detector, values in shortest round-trip
// form (std::to_chars), the same numbers `hotfire detect` writes into outputs.csv:
//   t_ns,detector,residual,delta,s1,s2,flags
// then `closed <session id> <samples> samples <alarm events> events`. Errors go to standard
// error with exit code 1.
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/recording_batcher.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/client/session_client.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/formats/run_config_proto.h"

namespace {

std::string Shortest(double value) {
  char text[64];
  const std::to_chars_result r = std::to_chars(text, text + sizeof text, value);
  return r.ec == std::errc() ? std::string(text, r.ptr) : "?";
}

// Prints each sample's outputs as they arrive (called from the streamer's thread, one call at a
// time, in sequence order).
class PrintingHandler : public hotfire::client::StreamHandler {
 public:
  explicit PrintingHandler(std::vector<std::string> detectors) : detectors_(std::move(detectors)) {}

  void OnOutputs(const hotfire::v1::Outputs& outputs) override {
    for (int i = 0; i < outputs.t_ns_size(); ++i) {
      for (int d = 0; d < outputs.detectors_size(); ++d) {
        const hotfire::v1::DetectorSeries& series = outputs.detectors(d);
        std::printf("%lld,%s,%s,%s,%s,%s,%u\n", static_cast<long long>(outputs.t_ns(i)),
                    d < static_cast<int>(detectors_.size()) ? detectors_[d].c_str() : "?",
                    Shortest(series.residual(i)).c_str(), Shortest(series.delta(i)).c_str(),
                    Shortest(series.s1(i)).c_str(), Shortest(series.s2(i)).c_str(), series.flags(i));
      }
    }
  }
  void OnEvent(const hotfire::v1::AlarmEvent&) override { ++events_; }
  int events() const { return events_; }

 private:
  const std::vector<std::string> detectors_;
  int events_ = 0;
};

int Fail(const std::string& what, const absl::Status& status) {
  std::fprintf(stderr, "client_consumer: %s: %s\n", what.c_str(), status.ToString().c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: HOTFIRE_TOKEN=... %s TARGET CONFIG.json RECORDING.csv SAMPLES RUN_ID\n", argv[0]);
    return 2;
  }
  const char* token = std::getenv("HOTFIRE_TOKEN");
  hotfire::client::ConnectionOptions connection;
  connection.target = argv[1];
  connection.token = token != nullptr ? token : "";
  const int64_t samples = std::atoll(argv[4]);
  const std::string run_id = argv[5];

  absl::StatusOr<hotfire::RunConfig> config = hotfire::formats::ReadRunConfigJson(argv[2]);
  if (!config.ok()) return Fail("configuration", config.status());
  absl::StatusOr<hotfire::Recording> recording = hotfire::formats::ReadRecordingCsv(argv[3]);
  if (!recording.ok()) return Fail("recording", recording.status());
  if (samples < 1 || samples > recording->size()) {
    std::fprintf(stderr, "client_consumer: SAMPLES must be in [1, %lld], got %s\n",
                 static_cast<long long>(recording->size()), argv[4]);
    return 2;
  }
  recording->time_ns.resize(samples);
  for (std::vector<double>& column : recording->columns) column.resize(samples);

  absl::StatusOr<hotfire::client::SessionClient> client = hotfire::client::SessionClient::Connect(connection);
  if (!client.ok()) return Fail("connect", client.status());
  hotfire::v1::CreateSessionRequest create;
  create.set_run_id(run_id);
  *create.mutable_config() = hotfire::formats::RunConfigToProto(*config);
  create.mutable_config()->set_run_id(run_id);
  create.mutable_record()->set_t0_ns(recording->time_ns[0]);
  create.mutable_record()->set_description("examples/client_consumer");
  absl::StatusOr<hotfire::v1::CreateSessionResponse> created = client->CreateSession(create);
  if (!created.ok()) return Fail("CreateSession", created.status());
  const hotfire::v1::Session& session = created->session();

  std::vector<std::string> detectors;
  for (const hotfire::v1::DetectorInfo& d : session.detectors()) detectors.push_back(d.name());
  PrintingHandler handler(detectors);
  std::printf("t_ns,detector,residual,delta,s1,s2,flags\n");
  absl::StatusOr<std::unique_ptr<hotfire::client::SampleStreamer>> streamer = hotfire::client::SampleStreamer::Start(
      client->channel(), connection, session.session_id(), &handler, hotfire::client::StreamerOptions{});
  if (!streamer.ok()) return Fail("StreamSamples", streamer.status());
  absl::StatusOr<hotfire::client::RecordingBatcher> batcher =
      hotfire::client::RecordingBatcher::Create(*recording, *config, /*batch_samples=*/50);
  if (!batcher.ok()) return Fail("batches", batcher.status());
  for (int64_t b = 0; b < batcher->batch_count(); ++b) {
    absl::StatusOr<int64_t> sent = (*streamer)->Send(batcher->Batch(b));
    if (!sent.ok()) return Fail("Send", sent.status());
  }
  if (absl::Status finished = (*streamer)->Finish(); !finished.ok()) return Fail("Finish", finished);

  absl::StatusOr<hotfire::v1::RunSummary> summary = client->CloseSession(session.session_id(), "example done");
  if (!summary.ok()) return Fail("CloseSession", summary.status());
  std::fflush(stdout);
  std::printf("closed %s %lld samples %d events\n", session.session_id().c_str(), static_cast<long long>(samples),
              handler.events());
  return 0;
}
