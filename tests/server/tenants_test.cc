#include "hotfire/server/tenants.h"

#include <atomic>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "gtest/gtest.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::server {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// SHA-256 of test tokens, computed outside this code (`printf %s alpha-writer | sha256sum`).
constexpr char kAlphaWriterSha[] = "e9a982a72ff30b7db8d1535046a81e5fb3b8d1dcda8df9fc6abbc3a03a7ac518";
constexpr char kAlphaOperatorSha[] = "d82200df124541fa2be4dea9fd4d173f685d9ce53e523efb3da415cda1fbebda";
constexpr char kAlphaViewerSha[] = "48bfeb9cf5dfbb273a11f99249a5030383c4d73cec478236e16c12489bfac80a";
constexpr char kBetaWriterSha[] = "af2470f68311bb522eaa756d596c9a76735230a2de8f6c84045b605e353d2a12";
constexpr char kFreshTokenSha[] = "5e2040ab40dda85da03488a044e0fe9b344d6479f9e26ae74d72d9e784e1d0c0";

// Two tenants: alpha with three roles and a quota, beta with one writer and no quotas.
std::string AlphaBetaJson() {
  return absl::StrCat(R"({"tenants": [
    {"name": "alpha", "tokens": [
       {"sha256": ")", kAlphaWriterSha, R"(", "role": "ROLE_WRITER", "label": "bench daq"},
       {"sha256": ")", kAlphaOperatorSha, R"(", "role": "ROLE_OPERATOR", "label": "conductor"},
       {"sha256": ")", kAlphaViewerSha, R"(", "role": "ROLE_VIEWER", "label": "dashboard"}],
     "quotas": {"max_open_sessions": 3}},
    {"name": "beta", "tokens": [
       {"sha256": ")", kBetaWriterSha, R"(", "role": "ROLE_WRITER", "label": "beta daq"}]}]})");
}

// After a reload: alpha-writer demoted to viewer, alpha-operator/viewer and beta gone, a new
// tenant gamma holding fresh-token.
std::string ReloadedJson() {
  return absl::StrCat(R"({"tenants": [
    {"name": "alpha", "tokens": [
       {"sha256": ")", kAlphaWriterSha, R"(", "role": "ROLE_VIEWER", "label": "demoted"}]},
    {"name": "gamma", "tokens": [
       {"sha256": ")", kFreshTokenSha, R"(", "role": "ROLE_WRITER", "label": "new"}]}]})");
}

v1::TenantsFile MustParse(const std::string& json) {
  absl::StatusOr<v1::TenantsFile> file = ParseTenantsJson(json);
  EXPECT_TRUE(file.ok()) << file.status();
  return file.ok() ? *file : v1::TenantsFile();
}

std::string WriteTempFile(const std::string& name, const std::string& contents) {
  const std::string path = absl::StrCat(::testing::TempDir(), "/", name);
  EXPECT_TRUE(formats::WriteTextFileAtomically(path, contents).ok());
  return path;
}

// --- ParseTenantsJson ------------------------------------------------------------------------

TEST(ParseTenantsJsonTest, ParsesAGoodFileIntoTheProto) {
  absl::StatusOr<v1::TenantsFile> file = ParseTenantsJson(AlphaBetaJson());
  ASSERT_TRUE(file.ok()) << file.status();
  ASSERT_EQ(file->tenants_size(), 2);
  EXPECT_EQ(file->tenants(0).name(), "alpha");
  ASSERT_EQ(file->tenants(0).tokens_size(), 3);
  EXPECT_EQ(file->tenants(0).tokens(1).sha256(), kAlphaOperatorSha);
  EXPECT_EQ(file->tenants(0).tokens(1).role(), v1::ROLE_OPERATOR);
  EXPECT_EQ(file->tenants(0).tokens(1).label(), "conductor");
  EXPECT_TRUE(file->tenants(0).quotas().has_max_open_sessions());
  EXPECT_EQ(file->tenants(0).quotas().max_open_sessions(), 3);
  EXPECT_FALSE(file->tenants(0).quotas().has_burst_s());
  EXPECT_EQ(file->tenants(1).name(), "beta");
}

TEST(ParseTenantsJsonTest, AcceptsAnEmptyFileAsNoTenants) {
  absl::StatusOr<v1::TenantsFile> file = ParseTenantsJson("{}");
  ASSERT_TRUE(file.ok()) << file.status();
  EXPECT_EQ(file->tenants_size(), 0);
}

TEST(ParseTenantsJsonTest, AcceptsLowerCamelCaseFieldNamesOfTheJsonMapping) {
  absl::StatusOr<v1::TenantsFile> file =
      ParseTenantsJson(R"({"tenants": [{"name": "a", "quotas": {"maxOpenSessions": 2, "burstS": 0.25}}]})");
  ASSERT_TRUE(file.ok()) << file.status();
  EXPECT_EQ(file->tenants(0).quotas().max_open_sessions(), 2);
  EXPECT_DOUBLE_EQ(file->tenants(0).quotas().burst_s(), 0.25);
}

TEST(ParseTenantsJsonTest, AcceptsTheLongestNameAndEveryAllowedCharacter) {
  const std::string name = "abcdefghijklmnopqrstuvwxyz0123456789_-" + std::string(26, 'x');  // 64
  ASSERT_EQ(name.size(), 64u);
  EXPECT_TRUE(ParseTenantsJson(absl::StrCat(R"({"tenants": [{"name": ")", name, R"("}]})")).ok());
}

struct BadFileCase {
  std::string test_name;
  std::string json;
  std::vector<std::string> message_parts;  // each must appear in the error message
};

std::string Token(const std::string& sha, const std::string& role = "ROLE_WRITER") {
  return absl::StrCat(R"({"sha256": ")", sha, R"(", "role": ")", role, R"("})");
}

std::string OneTenant(const std::string& tokens, const std::string& quotas = "{}") {
  return absl::StrCat(R"({"tenants": [{"name": "alpha", "tokens": [)", tokens,
                      R"(], "quotas": )", quotas, "}]}");
}

std::vector<BadFileCase> ValidationCases() {
  const std::string upper = absl::AsciiStrToUpper(std::string(kAlphaWriterSha));
  std::string one_upper = kAlphaWriterSha;
  one_upper[10] = 'A';  // position 10 of e9a982a72f|f... is a letter made uppercase
  return {
      {"DuplicateTenantName",
       R"({"tenants": [{"name": "alpha"}, {"name": "beta"}, {"name": "alpha"}]})",
       {"tenants[2].name", "duplicates tenants[0].name"}},
      {"NameWithUppercase", R"({"tenants": [{"name": "Alpha"}]})", {"tenants[0].name", "[a-z0-9_-]"}},
      {"NameWithSpace", R"({"tenants": [{"name": "ok"}, {"name": "a b"}]})", {"tenants[1].name"}},
      {"NameWithDot", R"({"tenants": [{"name": "a.b"}]})", {"tenants[0].name"}},
      {"EmptyName", R"({"tenants": [{"tokens": []}]})", {"tenants[0].name: required"}},
      {"NameTooLong",
       absl::StrCat(R"({"tenants": [{"name": ")", std::string(65, 'a'), R"("}]})"),
       {"tenants[0].name", "at most 64", "got 65"}},
      {"HashTooShort", OneTenant(Token(std::string(kAlphaWriterSha).substr(0, 63))),
       {"tenants[0].tokens[0].sha256", "64 lowercase hex", "got 63"}},
      {"HashTooLong", OneTenant(Token(std::string(kAlphaWriterSha) + "0")),
       {"tenants[0].tokens[0].sha256", "got 65"}},
      {"HashUppercase", OneTenant(Token(upper)), {"tenants[0].tokens[0].sha256", "uppercase"}},
      {"HashOneUppercaseDigit", OneTenant(Token(one_upper)),
       {"tenants[0].tokens[0].sha256", "character 10 is an uppercase"}},
      {"HashNotHex", OneTenant(Token(std::string(63, 'a') + "g")),
       {"tenants[0].tokens[0].sha256", "character 63 is not a hex digit"}},
      {"HashMissing", OneTenant(R"({"role": "ROLE_WRITER"})"),
       {"tenants[0].tokens[0].sha256: required"}},
      {"DuplicateHashAcrossTenants",
       absl::StrCat(R"({"tenants": [{"name": "a", "tokens": [)", Token(kAlphaWriterSha),
                    R"(]}, {"name": "b", "tokens": [)", Token(kBetaWriterSha), ",",
                    Token(kAlphaWriterSha, "ROLE_VIEWER"), "]}]}"),
       {"tenants[1].tokens[1].sha256", "tenants[0].tokens[0].sha256"}},
      {"DuplicateHashWithinATenant",
       OneTenant(absl::StrCat(Token(kAlphaWriterSha), ",", Token(kAlphaWriterSha, "ROLE_VIEWER"))),
       {"tenants[0].tokens[1].sha256", "tenants[0].tokens[0].sha256"}},
      {"RoleMissing", OneTenant(absl::StrCat(R"({"sha256": ")", kAlphaWriterSha, R"("})")),
       {"tenants[0].tokens[0].role: required"}},
      {"RoleUnspecified", OneTenant(Token(kAlphaWriterSha, "ROLE_UNSPECIFIED")),
       {"tenants[0].tokens[0].role: required"}},
      {"RoleNumberNamingNoRole",
       OneTenant(absl::StrCat(R"({"sha256": ")", kAlphaWriterSha, R"(", "role": 7})")),
       {"tenants[0].tokens[0].role", "got 7"}},
      {"LabelWithNewline",
       OneTenant(absl::StrCat(R"({"sha256": ")", kAlphaWriterSha,
                              R"(", "role": "ROLE_WRITER", "label": "a\nb"})")),
       {"tenants[0].tokens[0].label", "control characters"}},
      {"LabelTooLong",
       OneTenant(absl::StrCat(R"({"sha256": ")", kAlphaWriterSha, R"(", "role": "ROLE_WRITER", "label": ")",
                              std::string(129, 'x'), R"("})")),
       {"tenants[0].tokens[0].label", "at most 128", "got 129"}},
      {"NegativeMaxOpenSessions", OneTenant("", R"({"max_open_sessions": -1})"),
       {"tenants[0].quotas.max_open_sessions", "> 0", "got -1"}},
      {"ZeroMaxOpenSessions", OneTenant("", R"({"max_open_sessions": 0})"),
       {"tenants[0].quotas.max_open_sessions", "got 0"}},
      {"NegativeSampleRate", OneTenant("", R"({"max_samples_per_second": -5})"),
       {"tenants[0].quotas.max_samples_per_second", "got -5"}},
      {"NanSampleRate", OneTenant("", R"({"max_samples_per_second": "NaN"})"),
       {"tenants[0].quotas.max_samples_per_second", "finite"}},
      {"InfiniteSampleRate", OneTenant("", R"({"max_samples_per_second": "Infinity"})"),
       {"tenants[0].quotas.max_samples_per_second", "finite"}},
      {"NegativeBurst", OneTenant("", R"({"burst_s": -0.5})"),
       {"tenants[0].quotas.burst_s", "got -0.5"}},
      {"NegativeDetectors", OneTenant("", R"({"max_detectors_per_session": -2})"),
       {"tenants[0].quotas.max_detectors_per_session", "got -2"}},
  };
}

// Refused by protobuf's JSON mapping itself (which names the path in parentheses).
std::vector<BadFileCase> JsonMappingCases() {
  return {
      {"RoleUnknownName", OneTenant(Token(kAlphaWriterSha, "ROLE_ADMIN")),
       {"invalid JSON", "tenants[0].tokens[0].role", "ROLE_ADMIN"}},
      {"UnknownTopLevelField", R"({"tenants": [], "tenant": []})", {"invalid JSON", "tenant: Cannot find field"}},
      {"UnknownTenantField", R"({"tenants": [{"name": "a", "nmae": "b"}]})",
       {"invalid JSON", "(tenants[0]) nmae"}},
      {"UnknownQuotaField", OneTenant("", R"({"max_sessions": 3})"),
       {"invalid JSON", "(tenants[0].quotas) max_sessions"}},
      {"NotJson", "tenants: []", {"invalid JSON"}},
      {"WrongType", R"({"tenants": 3})", {"invalid JSON", "tenants"}},
  };
}

class ParseTenantsJsonBadFileTest : public ::testing::TestWithParam<BadFileCase> {};

TEST_P(ParseTenantsJsonBadFileTest, IsInvalidArgumentNamingTheField) {
  const BadFileCase& c = GetParam();
  absl::StatusOr<v1::TenantsFile> file = ParseTenantsJson(c.json);
  ASSERT_FALSE(file.ok()) << c.json;
  EXPECT_EQ(file.status().code(), absl::StatusCode::kInvalidArgument) << file.status();
  for (const std::string& part : c.message_parts) {
    EXPECT_THAT(std::string(file.status().message()), HasSubstr(part));
  }
}

class LoadFromProtoBadFileTest : public ::testing::TestWithParam<BadFileCase> {};

TEST_P(LoadFromProtoBadFileTest, IsRefusedWithTheSameErrorAndLeavesTheTableEmpty) {
  // The same validation guards a table built in code: parse with the JSON mapping alone (no
  // validation), then hand the proto to the registry.
  const BadFileCase& c = GetParam();
  v1::TenantsFile proto;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(c.json, &proto).ok()) << c.json;
  TenantRegistry registry{QuotaDefaults{}};
  const absl::Status status = registry.LoadFromProto(proto);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
  for (const std::string& part : c.message_parts) {
    EXPECT_THAT(std::string(status.message()), HasSubstr(part));
  }
  EXPECT_EQ(registry.tenant_count(), 0);
}

const auto kCaseName = [](const auto& info) { return info.param.test_name; };
INSTANTIATE_TEST_SUITE_P(Validation, ParseTenantsJsonBadFileTest, ::testing::ValuesIn(ValidationCases()),
                         kCaseName);
INSTANTIATE_TEST_SUITE_P(JsonMapping, ParseTenantsJsonBadFileTest, ::testing::ValuesIn(JsonMappingCases()),
                         kCaseName);
INSTANTIATE_TEST_SUITE_P(Validation, LoadFromProtoBadFileTest, ::testing::ValuesIn(ValidationCases()),
                         kCaseName);

// --- RoleName ----------------------------------------------------------------------------------

TEST(RoleNameTest, NamesEachRoleInLowercase) {
  EXPECT_EQ(RoleName(Role::kViewer), "viewer");
  EXPECT_EQ(RoleName(Role::kOperator), "operator");
  EXPECT_EQ(RoleName(Role::kWriter), "writer");
}

// --- TenantRegistry ----------------------------------------------------------------------------

QuotaDefaults SmallCaps() {
  QuotaDefaults caps;
  caps.max_open_sessions = 10;
  caps.max_samples_per_second = 5'000;
  caps.burst_s = 2.0;
  caps.max_detectors_per_session = 6;
  return caps;
}

TEST(TenantRegistryTest, KnowsNoTenantBeforeTheFirstLoad) {
  TenantRegistry registry{QuotaDefaults{}};
  EXPECT_EQ(registry.tenant_count(), 0);
  EXPECT_EQ(registry.Authenticate("alpha-writer").status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_FALSE(registry.TenantQuotas("alpha").has_value());
}

struct RoleCase {
  std::string token;
  std::string tenant;
  Role role;
  std::string label;
};

class TenantRegistryRoleTest : public ::testing::TestWithParam<RoleCase> {};

TEST_P(TenantRegistryRoleTest, AuthenticatesTheTokenAsItsTenantRoleAndLabel) {
  TenantRegistry registry(SmallCaps());
  ASSERT_TRUE(registry.LoadFromProto(MustParse(AlphaBetaJson())).ok());
  const RoleCase& c = GetParam();
  absl::StatusOr<Principal> principal = registry.Authenticate(c.token);
  ASSERT_TRUE(principal.ok()) << principal.status();
  EXPECT_EQ(principal->tenant, c.tenant);
  EXPECT_EQ(principal->role, c.role);
  EXPECT_EQ(principal->label, c.label);
}

INSTANTIATE_TEST_SUITE_P(
    EveryRole, TenantRegistryRoleTest,
    ::testing::Values(RoleCase{"alpha-writer", "alpha", Role::kWriter, "bench daq"},
                      RoleCase{"alpha-operator", "alpha", Role::kOperator, "conductor"},
                      RoleCase{"alpha-viewer", "alpha", Role::kViewer, "dashboard"},
                      RoleCase{"beta-writer", "beta", Role::kWriter, "beta daq"}),
    [](const auto& info) { return info.param.tenant + "_" + std::string(RoleName(info.param.role)); });

class TenantRegistryUnknownTokenTest : public ::testing::TestWithParam<std::string> {};

TEST_P(TenantRegistryUnknownTokenTest, IsUnauthenticated) {
  TenantRegistry registry{QuotaDefaults{}};
  ASSERT_TRUE(registry.LoadFromProto(MustParse(AlphaBetaJson())).ok());
  absl::StatusOr<Principal> principal = registry.Authenticate(GetParam());
  EXPECT_EQ(principal.status().code(), absl::StatusCode::kUnauthenticated);
}

INSTANTIATE_TEST_SUITE_P(
    NearMissesAndStrangers, TenantRegistryUnknownTokenTest,
    ::testing::Values("", "nobody", "alpha-write", "alpha-writer ", "Alpha-writer", "alpha-writerX",
                      // the stored hash itself is not a token
                      kAlphaWriterSha, std::string("alpha-writer\0", 13)));

TEST(TenantRegistryTest, EmptyTokenIsUnauthenticatedSayingSo) {
  TenantRegistry registry{QuotaDefaults{}};
  const absl::Status status = registry.Authenticate("").status();
  EXPECT_EQ(status.code(), absl::StatusCode::kUnauthenticated);
  EXPECT_THAT(std::string(status.message()), HasSubstr("empty"));
}

TEST(TenantRegistryTest, UnknownTokenMessageNeverEchoesTheToken) {
  TenantRegistry registry{QuotaDefaults{}};
  const absl::Status status = registry.Authenticate("secret-guess").status();
  EXPECT_EQ(status.code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(std::string(status.message()), "unknown token");
}

TEST(TenantRegistryTest, UnsetQuotasTakeTheServerDefaults) {
  TenantRegistry registry(SmallCaps());
  ASSERT_TRUE(registry.LoadFromProto(MustParse(AlphaBetaJson())).ok());
  const std::optional<Quotas> beta = registry.TenantQuotas("beta");
  ASSERT_TRUE(beta.has_value());
  EXPECT_EQ(beta->max_open_sessions, 10);
  EXPECT_EQ(beta->max_samples_per_second, 5'000);
  EXPECT_EQ(beta->burst_s, 2.0);
  EXPECT_EQ(beta->max_detectors_per_session, 6);
}

TEST(TenantRegistryTest, QuotasBelowTheCapsAreKeptAsSet) {
  TenantRegistry registry(SmallCaps());
  ASSERT_TRUE(registry
                  .LoadFromProto(MustParse(R"({"tenants": [{"name": "a", "quotas": {
                      "max_open_sessions": 4, "max_samples_per_second": 1500.5,
                      "burst_s": 0.25, "max_detectors_per_session": 2}}]})"))
                  .ok());
  const std::optional<Quotas> a = registry.TenantQuotas("a");
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->max_open_sessions, 4);
  EXPECT_EQ(a->max_samples_per_second, 1500.5);
  EXPECT_EQ(a->burst_s, 0.25);
  EXPECT_EQ(a->max_detectors_per_session, 2);
}

TEST(TenantRegistryTest, QuotasAboveTheCapsAreCappedNotRefused) {
  TenantRegistry registry(SmallCaps());
  ASSERT_TRUE(registry
                  .LoadFromProto(MustParse(R"({"tenants": [{"name": "a", "quotas": {
                      "max_open_sessions": 11, "max_samples_per_second": 1e9,
                      "burst_s": 30, "max_detectors_per_session": 2147483647}}]})"))
                  .ok());
  const std::optional<Quotas> a = registry.TenantQuotas("a");
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->max_open_sessions, 10);
  EXPECT_EQ(a->max_samples_per_second, 5'000);
  EXPECT_EQ(a->burst_s, 2.0);
  EXPECT_EQ(a->max_detectors_per_session, 6);
}

TEST(TenantRegistryTest, QuotaExactlyAtTheCapIsTheCap) {
  TenantRegistry registry(SmallCaps());
  ASSERT_TRUE(
      registry.LoadFromProto(MustParse(R"({"tenants": [{"name": "a", "quotas": {"max_open_sessions": 10}}]})"))
          .ok());
  EXPECT_EQ(registry.TenantQuotas("a")->max_open_sessions, 10);
}

TEST(TenantRegistryTest, PrincipalCarriesItsTenantsResolvedQuotas) {
  TenantRegistry registry(SmallCaps());
  ASSERT_TRUE(registry.LoadFromProto(MustParse(AlphaBetaJson())).ok());
  absl::StatusOr<Principal> viewer = registry.Authenticate("alpha-viewer");
  ASSERT_TRUE(viewer.ok());
  EXPECT_EQ(viewer->quotas.max_open_sessions, 3);  // set in the file, under the cap of 10
  EXPECT_EQ(viewer->quotas.max_samples_per_second, 5'000);
  EXPECT_EQ(viewer->quotas.burst_s, 2.0);
  EXPECT_EQ(viewer->quotas.max_detectors_per_session, 6);
}

TEST(TenantRegistryTest, UnknownTenantHasNoQuotas) {
  TenantRegistry registry{QuotaDefaults{}};
  ASSERT_TRUE(registry.LoadFromProto(MustParse(AlphaBetaJson())).ok());
  EXPECT_EQ(registry.tenant_count(), 2);
  EXPECT_FALSE(registry.TenantQuotas("gamma").has_value());
  EXPECT_FALSE(registry.TenantQuotas("").has_value());
}

TEST(TenantRegistryTest, ATenantWithoutTokensCountsButAuthenticatesNobody) {
  TenantRegistry registry{QuotaDefaults{}};
  ASSERT_TRUE(registry.LoadFromProto(MustParse(R"({"tenants": [{"name": "retired"}]})")).ok());
  EXPECT_EQ(registry.tenant_count(), 1);
  EXPECT_TRUE(registry.TenantQuotas("retired").has_value());
}

TEST(TenantRegistryTest, LoadReadsTheFile) {
  const std::string path = WriteTempFile("tenants_good.json", AlphaBetaJson());
  TenantRegistry registry{QuotaDefaults{}};
  ASSERT_TRUE(registry.Load(path).ok());
  EXPECT_EQ(registry.tenant_count(), 2);
  EXPECT_EQ(registry.Authenticate("alpha-operator")->role, Role::kOperator);
}

TEST(TenantRegistryTest, BadFileKeepsThePreviousTableAndNamesThePathAndField) {
  const std::string good = WriteTempFile("tenants_keep_good.json", AlphaBetaJson());
  const std::string bad = WriteTempFile(
      "tenants_keep_bad.json", absl::StrCat(R"({"tenants": [{"name": "alpha", "tokens": [)",
                                            Token(kFreshTokenSha, "ROLE_UNSPECIFIED"), "]}]}"));
  TenantRegistry registry{QuotaDefaults{}};
  ASSERT_TRUE(registry.Load(good).ok());

  const absl::Status status = registry.Load(bad);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(status.message()), StartsWith(bad + ": "));
  EXPECT_THAT(std::string(status.message()), HasSubstr("tenants[0].tokens[0].role"));

  EXPECT_EQ(registry.tenant_count(), 2);
  EXPECT_EQ(registry.Authenticate("beta-writer")->tenant, "beta");
  EXPECT_EQ(registry.Authenticate("fresh-token").status().code(), absl::StatusCode::kUnauthenticated);
}

TEST(TenantRegistryTest, UnparsableFileKeepsThePreviousTable) {
  const std::string bad = WriteTempFile("tenants_unparsable.json", R"({"tenants": [)");
  TenantRegistry registry{QuotaDefaults{}};
  ASSERT_TRUE(registry.LoadFromProto(MustParse(AlphaBetaJson())).ok());
  const absl::Status status = registry.Load(bad);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(status.message()), StartsWith(bad + ": invalid JSON"));
  EXPECT_EQ(registry.Authenticate("alpha-writer")->role, Role::kWriter);
}

TEST(TenantRegistryTest, MissingFileIsNotFoundNamingThePathAndKeepsThePreviousTable) {
  const std::string missing = absl::StrCat(::testing::TempDir(), "/no_such_tenants.json");
  TenantRegistry registry{QuotaDefaults{}};
  ASSERT_TRUE(registry.LoadFromProto(MustParse(AlphaBetaJson())).ok());
  const absl::Status status = registry.Load(missing);
  EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(status.message()), HasSubstr(missing));
  EXPECT_EQ(registry.tenant_count(), 2);
}

TEST(TenantRegistryTest, ReloadSwapsRolesTokensAndTenants) {
  const std::string path = WriteTempFile("tenants_reload.json", AlphaBetaJson());
  TenantRegistry registry(SmallCaps());
  ASSERT_TRUE(registry.Load(path).ok());
  ASSERT_EQ(registry.Authenticate("alpha-writer")->role, Role::kWriter);

  ASSERT_TRUE(formats::WriteTextFileAtomically(path, ReloadedJson()).ok());
  ASSERT_TRUE(registry.Load(path).ok());

  absl::StatusOr<Principal> demoted = registry.Authenticate("alpha-writer");
  ASSERT_TRUE(demoted.ok());
  EXPECT_EQ(demoted->role, Role::kViewer);
  EXPECT_EQ(demoted->label, "demoted");
  EXPECT_EQ(demoted->quotas.max_open_sessions, 10);  // alpha's quota of 3 is gone with the old file
  EXPECT_EQ(registry.Authenticate("alpha-operator").status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(registry.Authenticate("beta-writer").status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(registry.Authenticate("fresh-token")->tenant, "gamma");
  EXPECT_FALSE(registry.TenantQuotas("beta").has_value());
  EXPECT_TRUE(registry.TenantQuotas("gamma").has_value());
  EXPECT_EQ(registry.tenant_count(), 2);
}

TEST(TenantRegistryTest, ReloadWithAnEmptyFileRevokesEveryToken) {
  TenantRegistry registry{QuotaDefaults{}};
  ASSERT_TRUE(registry.LoadFromProto(MustParse(AlphaBetaJson())).ok());
  ASSERT_TRUE(registry.LoadFromProto(v1::TenantsFile()).ok());
  EXPECT_EQ(registry.tenant_count(), 0);
  EXPECT_EQ(registry.Authenticate("alpha-writer").status().code(), absl::StatusCode::kUnauthenticated);
}

// One answer of a table to one token: the principal's identity, or the error code.
std::string Answer(const absl::StatusOr<Principal>& principal) {
  if (!principal.ok()) return absl::StrCat("error:", static_cast<int>(principal.status().code()));
  return absl::StrCat(principal->tenant, "/", std::string(RoleName(principal->role)), "/", principal->label, "/",
                      principal->quotas.max_open_sessions);
}

TEST(TenantRegistryTest, ConcurrentAuthenticateDuringReloadsSeesOneTableOrTheOther) {
  const v1::TenantsFile first = MustParse(AlphaBetaJson());
  const v1::TenantsFile second = MustParse(ReloadedJson());
  const std::string bad_path = WriteTempFile("tenants_concurrent_bad.json", R"({"tenants": 1})");
  const std::vector<std::string> tokens = {"alpha-writer", "alpha-operator", "beta-writer",
                                           "fresh-token", "nobody"};

  // Each token's answer under each table, computed single-threaded beforehand.
  std::vector<std::string> first_answers, second_answers;
  {
    TenantRegistry reference(SmallCaps());
    ASSERT_TRUE(reference.LoadFromProto(first).ok());
    for (const std::string& t : tokens) first_answers.push_back(Answer(reference.Authenticate(t)));
    ASSERT_TRUE(reference.LoadFromProto(second).ok());
    for (const std::string& t : tokens) second_answers.push_back(Answer(reference.Authenticate(t)));
  }
  ASSERT_NE(first_answers, second_answers);

  TenantRegistry registry(SmallCaps());
  ASSERT_TRUE(registry.LoadFromProto(first).ok());
  std::atomic<bool> stop{false};
  std::atomic<int> wrong{0};
  std::atomic<long> seen_first{0}, seen_second{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 3; ++r) {
    readers.emplace_back([&, r] {
      for (size_t i = r; !stop.load(); ++i) {
        const size_t k = i % tokens.size();
        const std::string answer = Answer(registry.Authenticate(tokens[k]));
        if (answer == first_answers[k]) ++seen_first;
        if (answer == second_answers[k]) ++seen_second;
        if (answer != first_answers[k] && answer != second_answers[k]) ++wrong;
        const int count = registry.tenant_count();
        if (count != 2) ++wrong;  // both tables have two tenants
      }
    });
  }
  int failed_loads = 0;
  // At least 2000 reloads, and on until the readers have authenticated 3000 times between them: on
  // a loaded machine the readers may not be scheduled at all during the first 2000 (the reads are
  // what is being tested, so wait for them; bounded so that a broken reader cannot hang the test).
  for (int reload = 0; reload < 2'000 || (seen_first + seen_second + wrong < 3'000 && reload < 20'000'000);
       ++reload) {
    if (!registry.LoadFromProto(reload % 2 == 0 ? second : first).ok()) ++failed_loads;
    if (reload % 100 == 0 && registry.Load(bad_path).ok()) ++failed_loads;  // must be refused
    if (reload >= 2'000) std::this_thread::yield();
  }
  stop = true;
  for (std::thread& t : readers) t.join();
  EXPECT_EQ(failed_loads, 0);
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_GE(seen_first.load() + seen_second.load(), 3'000);
}

// --- The example tenants file ------------------------------------------------------------------

TEST(TenantsExampleTest, ParsesAndEveryListedTokenAuthenticatesWithItsRole) {
  const std::string dir = std::string(HOTFIRE_SOURCE_DIR) + "/deploy/";
  TenantRegistry registry{QuotaDefaults{}};
  ASSERT_TRUE(registry.Load(dir + "tenants.example.json").ok());

  absl::StatusOr<std::string> listed = formats::ReadTextFile(dir + "tenants.example.tokens.txt");
  ASSERT_TRUE(listed.ok()) << listed.status();
  std::vector<std::string> roles_seen;
  int lines = 0;
  for (absl::string_view line : absl::StrSplit(*listed, '\n', absl::SkipEmpty())) {
    ++lines;
    const std::vector<std::string> fields = absl::StrSplit(line, ' ');
    ASSERT_EQ(fields.size(), 3u) << "want `<tenant> <role> <token>`: " << line;
    const std::string& tenant = fields[0];
    const std::string& role = fields[1];
    const std::string& token = fields[2];
    EXPECT_THAT(token, StartsWith("example-loopback-only-"));
    absl::StatusOr<Principal> principal = registry.Authenticate(token);
    ASSERT_TRUE(principal.ok()) << token << ": " << principal.status();
    EXPECT_EQ(principal->tenant, tenant);
    EXPECT_EQ(RoleName(principal->role), role);
    EXPECT_THAT(principal->label, StartsWith("EXAMPLE loopback only"));
    roles_seen.push_back(role);
  }
  EXPECT_THAT(roles_seen, ::testing::IsSupersetOf({"writer", "operator", "viewer"}));

  // Every token of the file is listed (no hash whose token nobody can find).
  absl::StatusOr<v1::TenantsFile> file =
      ParseTenantsJson(*formats::ReadTextFile(dir + "tenants.example.json"));
  ASSERT_TRUE(file.ok());
  int hashes = 0;
  for (const v1::Tenant& t : file->tenants()) hashes += t.tokens_size();
  EXPECT_EQ(hashes, lines);
  EXPECT_EQ(registry.tenant_count(), 2);
}

// --- IsLoopbackPeer ----------------------------------------------------------------------------

struct PeerCase {
  std::string peer;
  bool loopback;
};

class IsLoopbackPeerTest : public ::testing::TestWithParam<PeerCase> {};

TEST_P(IsLoopbackPeerTest, ClassifiesThePeer) {
  EXPECT_EQ(IsLoopbackPeer(GetParam().peer), GetParam().loopback) << GetParam().peer;
}

INSTANTIATE_TEST_SUITE_P(
    Loopback, IsLoopbackPeerTest,
    ::testing::Values(PeerCase{"ipv4:127.0.0.1:5000", true}, PeerCase{"ipv4:127.0.0.1:1", true},
                      PeerCase{"ipv4:127.255.255.254:65535", true}, PeerCase{"ipv4:127.1.2.3:0", true},
                      PeerCase{"ipv6:[::1]:5000", true}, PeerCase{"ipv6:%5B::1%5D:5000", true},
                      PeerCase{"ipv6:%5b::1%5d:5000", true},
                      PeerCase{"ipv6:[0:0:0:0:0:0:0:1]:5000", true},
                      PeerCase{"ipv6:[::ffff:127.0.0.1]:5000", true},
                      PeerCase{"ipv6:%5B::ffff:127.9.8.7%5D:5000", true},
                      PeerCase{"unix:/run/hotfire/hotfired.sock", true}, PeerCase{"unix:", true},
                      PeerCase{"unix-abstract:hotfired", true}));

INSTANTIATE_TEST_SUITE_P(
    NotLoopback, IsLoopbackPeerTest,
    ::testing::Values(PeerCase{"ipv4:10.0.0.1:5000", false}, PeerCase{"ipv4:128.0.0.1:5000", false},
                      PeerCase{"ipv4:126.255.255.255:5000", false}, PeerCase{"ipv4:0.0.0.0:5000", false},
                      PeerCase{"ipv4:192.168.1.127:5000", false}, PeerCase{"ipv6:[::2]:5000", false},
                      PeerCase{"ipv6:[::]:5000", false}, PeerCase{"ipv6:[2001:db8::1]:5000", false},
                      PeerCase{"ipv6:[::ffff:10.0.0.1]:5000", false},
                      PeerCase{"ipv6:[::ffff:128.0.0.1]:5000", false},
                      PeerCase{"ipv6:[::127.0.0.1]:5000", false},  // IPv4-compatible, not mapped
                      PeerCase{"ipv6:[fe80::1%25eth0]:5000", false},
                      PeerCase{"dns:localhost:5000", false}));

INSTANTIATE_TEST_SUITE_P(
    Malformed, IsLoopbackPeerTest,
    ::testing::Values(PeerCase{"", false}, PeerCase{"127.0.0.1:5000", false},
                      PeerCase{"IPV4:127.0.0.1:5000", false}, PeerCase{"ipv4:127.0.0.1", false},
                      PeerCase{"ipv4:127.0.0.1:", false}, PeerCase{"ipv4:127.0.0.1:99999", false},
                      PeerCase{"ipv4:127.0.0.1:123456", false}, PeerCase{"ipv4:127.0.0.1:50a0", false},
                      PeerCase{"ipv4:127.0.0.1:5000 ", false}, PeerCase{"ipv4: 127.0.0.1:5000", false},
                      PeerCase{"ipv4:127.0.0:5000", false}, PeerCase{"ipv4:127.1:5000", false},
                      PeerCase{"ipv4:localhost:5000", false}, PeerCase{"ipv4:[::1]:5000", false},
                      PeerCase{"ipv6:::1:5000", false}, PeerCase{"ipv6:[::1]5000", false},
                      PeerCase{"ipv6:[::1]:", false}, PeerCase{"ipv6:[::1]", false},
                      PeerCase{"ipv6:%5B::1:5000", false}, PeerCase{"ipv6:%ZZ::1%5D:5000", false},
                      PeerCase{"ipv6:[::1]:5000%", false}, PeerCase{"ipv6:[127.0.0.1]:5000", false}));

}  // namespace
}  // namespace hotfire::server
