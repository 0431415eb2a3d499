#include "embert/rpc/daemon_config.h"

#include <algorithm>
#include <iterator>

#include "absl/strings/str_cat.h"
#include "embert/rpc/log_format.h"
#include "embert/rpc/quoted_value.h"

namespace embert::rpc {
namespace {

constexpr const char* kLogLevels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};

absl::Status Prefixed(const absl::Status& s) {
  return s.ok() ? s : absl::InvalidArgumentError(absl::StrCat("config: ", s.message()));
}

}  // namespace

absl::Status CheckDurability(const std::string& durability) {
  if (durability == "step" || durability == "interval") return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("durability = ", QuotedValue(durability), " is neither step nor interval"));
}

ListenSecurity DaemonConfig::Security() const {
  return {tls_cert, tls_key, tls_client_ca, unix_socket_group, !auth_tokens_file.empty()};
}

ServeSettings DaemonConfig::Serving() const { return {listen, Security(), auth_tokens_file, metrics_listen}; }

void DaemonConfig::SetUpLogging(const std::string& name) const {
  rpc::SetUpLogging(name, *ParseLogFormat("log_format", log_format), log_level);  // Validate() checked both
}

absl::Status DaemonConfig::Validate() const {
  if (std::none_of(std::begin(kLogLevels), std::end(kLogLevels),
                   [&](const char* l) { return log_level == l; })) {
    return absl::InvalidArgumentError(absl::StrCat(
        "config: log_level '", log_level, "' is not one of trace|debug|info|warn|error|critical|off"));
  }
  if (absl::StatusOr<LogFormat> f = ParseLogFormat("log_format", log_format); !f.ok()) {
    return Prefixed(f.status());
  }
  if (absl::Status s = CheckDurability(durability); !s.ok()) return Prefixed(s);
  return Prefixed(Serving().Validate());
}

}  // namespace embert::rpc
