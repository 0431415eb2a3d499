#include "embert/rpc/auth.h"

#include <openssl/evp.h>

#include <fstream>
#include <sstream>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace embert::rpc {
namespace {

bool ValidTenantName(absl::string_view name) {
  if (name.empty() || name.size() > kMaxTenantName) return false;
  for (char c : name) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-') return false;
  }
  return true;
}

bool ValidDigest(absl::string_view hex) {
  if (hex.size() != 64) return false;
  for (char c : hex) {
    if (!absl::ascii_isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

}  // namespace

std::string Sha256Hex(const std::string& data) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  // EVP_Digest with SHA-256 cannot fail for in-memory data
  EVP_Digest(data.data(), data.size(), digest, &length, EVP_sha256(), nullptr);
  static const char kHex[] = "0123456789abcdef";
  std::string hex(2 * length, '0');
  for (unsigned int i = 0; i < length; ++i) {
    hex[2 * i] = kHex[digest[i] >> 4];
    hex[2 * i + 1] = kHex[digest[i] & 15];
  }
  return hex;
}

absl::StatusOr<std::vector<TenantToken>> ParseTokensFile(const std::string& text, const std::string& origin) {
  std::vector<TenantToken> tenants;
  absl::flat_hash_set<std::string> names, digests;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    if (size_t hash = line.find('#'); hash != absl::string_view::npos) line = line.substr(0, hash);
    line = absl::StripAsciiWhitespace(line);
    if (line.empty()) continue;
    std::vector<absl::string_view> fields = absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    auto error = [&](const std::string& what) {
      return absl::InvalidArgumentError(absl::StrCat(origin, ":", line_number, ": ", what));
    };
    if (fields.size() != 2) {
      return error(absl::StrCat("expected `NAME SHA256HEX`, got ", fields.size(), " fields"));
    }
    if (!ValidTenantName(fields[0])) {
      return error(absl::StrCat("tenant name must be 1 to ", kMaxTenantName, " of [A-Za-z0-9._-]"));
    }
    if (!ValidDigest(fields[1])) {
      return error("the digest must be 64 hex digits (the SHA-256 of the token, e.g. from `sha256sum`)");
    }
    TenantToken t{std::string(fields[0]), absl::AsciiStrToLower(std::string(fields[1]))};
    if (!names.insert(t.name).second) return error(absl::StrCat("tenant '", t.name, "' is listed twice"));
    if (!digests.insert(t.sha256_hex).second) {
      return error(absl::StrCat("tenant '", t.name, "' has the same token as an earlier tenant"));
    }
    tenants.push_back(std::move(t));
  }
  return tenants;
}

absl::StatusOr<absl::flat_hash_map<std::string, std::string>> Authenticator::Read() const {
  std::ifstream in(path_);
  if (!in) return absl::NotFoundError(absl::StrCat("auth_tokens_file: cannot read '", path_, "'"));
  std::stringstream ss;
  ss << in.rdbuf();
  absl::StatusOr<std::vector<TenantToken>> tenants = ParseTokensFile(ss.str(), path_);
  if (!tenants.ok()) return tenants.status();
  absl::flat_hash_map<std::string, std::string> by_digest;
  for (TenantToken& t : *tenants) by_digest[t.sha256_hex] = std::move(t.name);
  return by_digest;
}

absl::StatusOr<std::unique_ptr<Authenticator>> Authenticator::Load(const std::string& path) {
  std::unique_ptr<Authenticator> a(new Authenticator(path));
  if (absl::Status s = a->Reload(); !s.ok()) return s;
  return a;
}

absl::Status Authenticator::Reload(int* tenants) {
  absl::StatusOr<absl::flat_hash_map<std::string, std::string>> table = Read();
  if (!table.ok()) return table.status();
  absl::MutexLock l(&mu_);
  by_digest_ = std::move(*table);
  if (tenants != nullptr) *tenants = static_cast<int>(by_digest_.size());
  return absl::OkStatus();
}

int Authenticator::size() const {
  absl::MutexLock l(&mu_);
  return static_cast<int>(by_digest_.size());
}

absl::StatusOr<std::string> Authenticator::Authenticate(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const {
  auto it = metadata.find("authorization");
  if (it == metadata.end()) {
    return absl::UnauthenticatedError(
        "this server needs a token: send `authorization: Bearer TOKEN` metadata (embert --token, "
        "$EMBERT_TOKEN)");
  }
  absl::string_view value(it->second.data(), it->second.size());
  // the scheme is case-insensitive (RFC 6750 section 2.1)
  constexpr absl::string_view kScheme = "bearer ";
  if (value.size() <= kScheme.size() || !absl::EqualsIgnoreCase(value.substr(0, kScheme.size()), kScheme)) {
    return absl::UnauthenticatedError("the authorization metadata is not `Bearer TOKEN`");
  }
  // the digest of the token, not the token, is what the table is keyed by, so a lookup's
  // timing says nothing about how close a guess is to a token
  const std::string digest = Sha256Hex(std::string(absl::StripAsciiWhitespace(value.substr(kScheme.size()))));
  absl::MutexLock l(&mu_);
  auto found = by_digest_.find(digest);
  if (found == by_digest_.end())
    return absl::UnauthenticatedError("the bearer token is not one this server knows");
  return found->second;
}

}  // namespace embert::rpc
