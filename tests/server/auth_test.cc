// The tokens file and the bearer-token check (rpc/auth.h).
#include "embert/rpc/auth.h"

#include <unistd.h>

#include <fstream>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"

namespace embert::rpc {
namespace {

// `printf %s alice | sha256sum`
constexpr const char* kAliceDigest = "2bd806c97f0e00af1a1fc3328fa763a9269723c8db8fac4f93af71db186d6e90";

TEST(Sha256Hex, MatchesKnownDigests) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("alice"), kAliceDigest);
}

TEST(ParseTokensFile, ReadsNamesAndDigestsSkippingCommentsAndBlankLines) {
  auto t = ParseTokensFile(
      absl::StrCat("# tenants\n\n  alice\t", kAliceDigest, "  # the first\nbob ", std::string(64, 'B'), "\n"),
      "tokens");
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->size(), 2u);
  EXPECT_EQ((*t)[0].name, "alice");
  EXPECT_EQ((*t)[0].sha256_hex, kAliceDigest);
  EXPECT_EQ((*t)[1].sha256_hex, std::string(64, 'b'));  // lower-cased
}

TEST(ParseTokensFile, RefusesMalformedLinesNamingTheLine) {
  const std::string d = std::string(64, 'a');
  struct Case {
    std::string text, message;
  } cases[] = {
      {"alice\n", "tokens:1: expected `NAME SHA256HEX`, got 1 fields"},
      {"# c\nalice " + d + " extra\n", "tokens:2: expected `NAME SHA256HEX`, got 3 fields"},
      {"al/ice " + d + "\n", "tokens:1: tenant name must be 1 to 64 of [A-Za-z0-9._-]"},
      {std::string(65, 'n') + " " + d + "\n", "tokens:1: tenant name must be"},
      {"alice abc\n", "tokens:1: the digest must be 64 hex digits"},
      {"alice " + std::string(64, 'g') + "\n", "tokens:1: the digest must be 64 hex digits"},
      {"alice " + d + "\nalice " + std::string(64, 'b') + "\n", "tokens:2: tenant 'alice' is listed twice"},
      {"alice " + d + "\nbob " + d + "\n", "tokens:2: tenant 'bob' has the same token as an earlier tenant"},
  };
  for (const Case& c : cases) {
    auto t = ParseTokensFile(c.text, "tokens");
    ASSERT_FALSE(t.ok()) << c.text;
    EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(t.status().message()).find(c.message), std::string::npos)
        << t.status() << " vs " << c.message;
  }
}

std::multimap<grpc::string_ref, grpc::string_ref> Metadata(const std::string& key, const std::string& value) {
  std::multimap<grpc::string_ref, grpc::string_ref> m;
  m.emplace(grpc::string_ref(key), grpc::string_ref(value));
  return m;
}

TEST(Authenticator, MapsABearerTokenToItsTenantAndReloads) {
  const std::string path = ::testing::TempDir() + "/tokens_" + std::to_string(getpid());
  { std::ofstream(path) << "alice " << kAliceDigest << "\n"; }
  auto auth = Authenticator::Load(path);
  ASSERT_TRUE(auth.ok()) << auth.status();
  std::string key = "authorization", good = "Bearer alice", lower = "bearer alice", bad = "Bearer bob",
              basic = "Basic YWxpY2U=";
  EXPECT_EQ(*(*auth)->Authenticate(Metadata(key, good)), "alice");
  EXPECT_EQ(*(*auth)->Authenticate(Metadata(key, lower)), "alice");
  for (const std::string* v : {&bad, &basic}) {
    auto r = (*auth)->Authenticate(Metadata(key, *v));
    EXPECT_EQ(r.status().code(), absl::StatusCode::kUnauthenticated) << *v;
    EXPECT_EQ(std::string(r.status().message()).find("bob"), std::string::npos) << "token echoed";
  }
  std::string other = "x-other";
  EXPECT_EQ((*auth)->Authenticate(Metadata(other, good)).status().code(), absl::StatusCode::kUnauthenticated);

  // a reload that fails keeps the table; one that succeeds replaces it
  { std::ofstream(path) << "broken\n"; }
  EXPECT_FALSE((*auth)->Reload().ok());
  EXPECT_EQ(*(*auth)->Authenticate(Metadata(key, good)), "alice");
  { std::ofstream(path) << "bob " << Sha256Hex("bob") << "\n"; }
  int tenants = 0;
  ASSERT_TRUE((*auth)->Reload(&tenants).ok());
  EXPECT_EQ(tenants, 1);
  EXPECT_EQ(*(*auth)->Authenticate(Metadata(key, bad)), "bob");
  EXPECT_FALSE((*auth)->Authenticate(Metadata(key, good)).ok());
  EXPECT_EQ(Authenticator::Load(path + ".missing").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace embert::rpc
