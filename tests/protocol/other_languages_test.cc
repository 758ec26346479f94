// The wire contract's names where no C++ can reach: the Python client and the nginx routing
// configuration spell them themselves. These tests read those files, so that a change of a
// constant in hotfire::protocol fails here until the other spellings follow.
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "gtest/gtest.h"
#include "hotfire/formats/text_file.h"
#include "hotfire/protocol/authorization.h"
#include "hotfire/protocol/routing_metadata.h"
#include "hotfire/protocol/status_reason.h"

namespace hotfire::protocol {
namespace {

std::string Source(const std::string& path) {
  absl::StatusOr<std::string> text = formats::ReadTextFile(absl::StrCat(HOTFIRE_SOURCE_DIR, "/", path));
  EXPECT_TRUE(text.ok()) << text.status();
  return text.ok() ? *text : std::string();
}

// `NAME = "value"`, a Python module constant.
std::string PythonConstant(const std::string& name, const std::string& value) {
  return absl::StrCat(name, " = \"", value, "\"");
}

TEST(OtherLanguagesTest, ThePythonClientSpellsTheReasonTrailerAndSessionLostAsThisLibrary) {
  const std::string errors = Source("clients/python/hotfire_client/errors.py");
  EXPECT_TRUE(absl::StrContains(errors, PythonConstant("REASON_TRAILER", kReasonTrailer)));
  EXPECT_TRUE(absl::StrContains(errors, PythonConstant("SESSION_LOST", kSessionLost)));
}

TEST(OtherLanguagesTest, ThePythonClientSpellsTheRoutingAndAuthorizationMetadataAsThisLibrary) {
  const std::string client = Source("clients/python/hotfire_client/client.py");
  EXPECT_TRUE(absl::StrContains(client, PythonConstant("RUN_ID_METADATA", kRunIdMetadata)));
  EXPECT_TRUE(absl::StrContains(client, PythonConstant("INSTANCE_METADATA", kInstanceMetadata)));
  // The value's prefix, as BearerAuthorization writes it before the token.
  EXPECT_TRUE(absl::StrContains(client, absl::StrCat("((\"", kAuthorizationMetadata, "\", \"",
                                                     BearerAuthorization(""), "\" + token),)")));
}

// nginx names a request header `$http_<name>`, lowercase with '-' as '_'.
std::string NginxVariable(const char* header) {
  return absl::StrCat("$http_", absl::StrReplaceAll(absl::AsciiStrToLower(header), {{"-", "_"}}));
}

TEST(OtherLanguagesTest, TheNginxRoutingHashesAndMapsTheKeysThisLibraryNames) {
  const std::string upstreams = Source("deploy/nginx/make-upstreams.py");
  EXPECT_TRUE(absl::StrContains(upstreams, absl::StrCat("hash ", NginxVariable(kRunIdMetadata), " consistent;")));
  EXPECT_TRUE(absl::StrContains(upstreams, absl::StrCat("map ", NginxVariable(kInstanceMetadata), " $hotfire_upstream")));
}

}  // namespace
}  // namespace hotfire::protocol
