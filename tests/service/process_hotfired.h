// hotfired as a real process for the process tests: a temporary directory with its tenants
// file, the process started on an ephemeral port (--port_file), its stderr (the JSON-lines log)
// in a file read back and parsed, and hotfire-health-probe run against it. Not thread-safe.
#ifndef HOTFIRE_TESTS_SERVICE_PROCESS_HOTFIRED_H_
#define HOTFIRE_TESTS_SERVICE_PROCESS_HOTFIRED_H_

#include <stdlib.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "hotfire/auth/token_hash.h"
#include "hotfire/v1/tenants.pb.h"
#include "process_child.h"

namespace hotfire::service::testing {

// A fresh directory under the test's temporary directory, removed with everything in it
// (kept, for a look at the logs, when HOTFIRE_KEEP_TEST_DIRS is set in the environment).
class TempDir {
 public:
  TempDir() {
    std::string pattern = ::testing::TempDir() + "hotfired_process_XXXXXX";
    if (::mkdtemp(pattern.data()) != nullptr) path_ = pattern;
    EXPECT_FALSE(path_.empty()) << "mkdtemp " << pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    if (path_.empty()) return;
    if (std::getenv("HOTFIRE_KEEP_TEST_DIRS") != nullptr) {
      std::fprintf(stderr, "kept %s\n", path_.c_str());
      return;
    }
    std::filesystem::remove_all(path_, ignored);
  }
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return absl::StrCat(path_, "/", name); }

 private:
  std::string path_;
};

// Writes `text` to `path` atomically (a reader sees the old file or the new one, never half).
inline bool WriteFileAtomically(const std::string& path, std::string_view text) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) return false;
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !written) return false;
  return std::rename(tmp.c_str(), path.c_str()) == 0;
}

// A tenants file's JSON: tenant "bench" with these tokens (stored hashed, as hotfired wants).
inline std::string TenantsJson(const std::vector<std::pair<std::string, v1::Role>>& tokens) {
  v1::TenantsFile file;
  v1::Tenant& tenant = *file.add_tenants();
  tenant.set_name("bench");
  for (const auto& [token, role] : tokens) {
    v1::TenantToken& t = *tenant.add_tokens();
    t.set_sha256(auth::HashToken(token));
    t.set_role(role);
    t.set_label(absl::StrCat("bench-", v1::Role_Name(role)));
  }
  std::string json;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  EXPECT_TRUE(google::protobuf::util::MessageToJsonString(file, &json, options).ok());
  return json;
}

// One line of hotfired's log: a flat JSON object of strings, integers and booleans, its values
// kept as text (strings unescaped). nullopt for a line that is not such an object.
using LogLine = std::map<std::string, std::string>;

inline std::optional<LogLine> ParseLogLine(std::string_view s) {
  size_t i = 0;
  auto skip_space = [&] {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
  };
  auto parse_string = [&](std::string* out) -> bool {
    if (i >= s.size() || s[i] != '"') return false;
    for (++i; i < s.size(); ++i) {
      const char c = s[i];
      if (c == '"') {
        ++i;
        return true;
      }
      if (c != '\\') {
        out->push_back(c);
        continue;
      }
      if (++i >= s.size()) return false;
      switch (s[i]) {
        case '"': out->push_back('"'); break;
        case '\\': out->push_back('\\'); break;
        case '/': out->push_back('/'); break;
        case 'n': out->push_back('\n'); break;
        case 'r': out->push_back('\r'); break;
        case 't': out->push_back('\t'); break;
        case 'u': {
          uint32_t code = 0;
          if (i + 4 >= s.size() || !absl::SimpleHexAtoi(absl::string_view(s.data() + i + 1, 4), &code)) return false;
          out->push_back(code < 0x80 ? static_cast<char>(code) : '?');
          i += 4;
          break;
        }
        default: return false;
      }
    }
    return false;
  };
  LogLine line;
  skip_space();
  if (i >= s.size() || s[i++] != '{') return std::nullopt;
  for (bool first = true;; first = false) {
    skip_space();
    if (i < s.size() && s[i] == '}' && first) {
      ++i;
      break;
    }
    std::string key, value;
    if (!parse_string(&key)) return std::nullopt;
    skip_space();
    if (i >= s.size() || s[i++] != ':') return std::nullopt;
    skip_space();
    if (i < s.size() && s[i] == '"') {
      if (!parse_string(&value)) return std::nullopt;
    } else {
      while (i < s.size() && s[i] != ',' && s[i] != '}' && s[i] != ' ') value.push_back(s[i++]);
      int64_t number;
      if (value != "true" && value != "false" && !absl::SimpleAtoi(value, &number)) return std::nullopt;
    }
    if (!line.emplace(std::move(key), std::move(value)).second) return std::nullopt;  // a key twice
    skip_space();
    if (i < s.size() && s[i] == ',') {
      ++i;
      continue;
    }
    if (i < s.size() && s[i] == '}') {
      ++i;
      break;
    }
    return std::nullopt;
  }
  skip_space();
  if (i != s.size()) return std::nullopt;
  return line;
}

class Hotfired {
 public:
  // Files go in `dir`, prefixed with `name` (two servers may share a directory).
  explicit Hotfired(const TempDir& dir, std::string name = "hotfired")
      : dir_(dir), tenants_path_(dir.File(name + ".tenants.json")), port_path_(dir.File(name + ".port")),
        log_path_(dir.File(name + ".log")), name_(std::move(name)) {}

  const std::string& tenants_path() const { return tenants_path_; }
  const std::string& log_path() const { return log_path_; }
  void WriteTenants(const std::vector<std::pair<std::string, v1::Role>>& tokens) {
    ASSERT_TRUE(WriteFileAtomically(tenants_path_, TenantsJson(tokens)));
  }

  // Starts hotfired on `host` port 0 with the tenants file and `flags`; waits for the port file.
  // False (and a test failure) if it exits or writes no port within the timeout.
  bool Start(const std::vector<std::string>& flags = {}, const std::string& host = "127.0.0.1") {
    host_ = host;
    std::remove(port_path_.c_str());
    std::vector<std::string> argv = {HOTFIRE_HOTFIRED_PATH, "--listen=" + host + ":0", "--port_file=" + port_path_,
                                     "--tenants=" + tenants_path_, "--metrics_listen=127.0.0.1:0"};
    argv.insert(argv.end(), flags.begin(), flags.end());
    absl::StatusOr<std::unique_ptr<ChildProcess>> child = ChildProcess::Start(argv, "", log_path_);
    EXPECT_TRUE(child.ok()) << child.status();
    if (!child.ok()) return false;
    process_ = *std::move(child);
    const absl::Time deadline = absl::Now() + absl::Seconds(30);
    while (absl::Now() < deadline) {
      if (std::string text = ReadWholeFile(port_path_); !text.empty() && text.back() == '\n') {
        EXPECT_TRUE(absl::SimpleAtoi(absl::StripAsciiWhitespace(text), &port_)) << text;
        return port_ > 0;
      }
      if (!process_->running()) break;
      absl::SleepFor(absl::Milliseconds(20));
    }
    ADD_FAILURE() << process_->command() << " did not start; its log:\n" << ReadWholeFile(log_path_);
    return false;
  }

  ChildProcess& process() { return *process_; }
  int port() const { return port_; }
  std::string address() const { return absl::StrCat(host_, ":", port_); }

  // The log's lines so far, raw.
  std::vector<std::string> RawLog() const {
    std::vector<std::string> lines;
    for (absl::string_view line : absl::StrSplit(ReadWholeFile(log_path_), '\n', absl::SkipEmpty())) {
      lines.emplace_back(line.data(), line.size());
    }
    return lines;
  }
  // The log's lines that parse as JSON objects.
  std::vector<LogLine> Log() const {
    std::vector<LogLine> lines;
    for (const std::string& raw : RawLog()) {
      if (std::optional<LogLine> line = ParseLogLine(raw)) lines.push_back(*std::move(line));
    }
    return lines;
  }
  // Lines whose "event" is `event`.
  std::vector<LogLine> Events(std::string_view event) const {
    std::vector<LogLine> found;
    for (LogLine& line : Log()) {
      if (line["event"] == event) found.push_back(std::move(line));
    }
    return found;
  }
  // Waits until at least `count` lines of `event` were logged.
  std::vector<LogLine> WaitForEvents(std::string_view event, size_t count = 1,
                                     absl::Duration timeout = absl::Seconds(30)) const {
    const absl::Time deadline = absl::Now() + timeout;
    std::vector<LogLine> found = Events(event);
    while (found.size() < count && absl::Now() < deadline) {
      absl::SleepFor(absl::Milliseconds(20));
      found = Events(event);
    }
    return found;
  }

  // hotfire-health-probe against this server: its exit code, and its line in `*out`.
  int Probe(const std::string& service, const std::vector<std::string>& flags = {}, std::string* out = nullptr,
            const std::string& address = "") const {
    std::vector<std::string> argv = {HOTFIRE_HEALTH_PROBE_PATH, "--addr=" + (address.empty() ? this->address() : address),
                                     "--service=" + service, "--timeout_s=10"};
    argv.insert(argv.end(), flags.begin(), flags.end());
    const std::string probe_out = dir_.File(absl::StrCat(name_, ".probe.", ++probes_, ".out"));
    ProcessResult result = RunProcess(argv, probe_out, dir_.File(absl::StrCat(name_, ".probe.err")));
    if (out != nullptr) *out = result.out;
    return result.exit_code;
  }

  // A channel of its own (a new connection: a local subchannel pool).
  std::shared_ptr<grpc::Channel> Channel(std::shared_ptr<grpc::ChannelCredentials> credentials = nullptr,
                                         const std::string& target_name_override = "") const {
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    if (!target_name_override.empty()) args.SetSslTargetNameOverride(target_name_override);
    return grpc::CreateCustomChannel(address(), credentials ? credentials : grpc::InsecureChannelCredentials(), args);
  }

 private:
  const TempDir& dir_;
  const std::string tenants_path_, port_path_, log_path_, name_;
  std::string host_ = "127.0.0.1";
  std::unique_ptr<ChildProcess> process_;
  int port_ = 0;
  mutable int probes_ = 0;
};

}  // namespace hotfire::service::testing

#endif  // HOTFIRE_TESTS_SERVICE_PROCESS_HOTFIRED_H_
