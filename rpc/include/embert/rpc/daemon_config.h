// The settings both daemons' configs have, with the same keys and meaning:
// where to listen, how the listeners are secured, the tokens, the metrics
// endpoint, the log level and format, the shutdown grace and the durability of what
// they keep. A daemon's config derives from DaemonConfig and builds its key
// table (config_table.h) with DaemonConfigKeys, so both parse, check, dump
// and flag these keys alike.
#ifndef EMBERT_RPC_DAEMON_CONFIG_H_
#define EMBERT_RPC_DAEMON_CONFIG_H_

#include <initializer_list>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "embert/rpc/config_table.h"
#include "embert/rpc/daemon_server.h"
#include "embert/rpc/server_support.h"

namespace embert::rpc {

struct DaemonConfig {
  // the daemon's own defaults for the two keys whose defaults differ
  DaemonConfig(std::string default_listen, int default_shutdown_grace_s)
      : listen{std::move(default_listen)}, shutdown_grace_s(default_shutdown_grace_s) {}

  std::vector<std::string> listen;  // "host:port" or "unix:/path"
  std::string log_level = "info";
  std::string log_format = "logfmt";  // logfmt or json (log_format.h)
  int shutdown_grace_s;               // in-flight calls get this long after SIGTERM
  // Security (docs/operations.md, Security): TLS on TCP addresses, the Unix
  // sockets' group, and tenants with tokens.
  std::string tls_cert, tls_key, tls_client_ca;
  std::string unix_socket_group;
  std::string auth_tokens_file;
  // what the daemon keeps in its state_dir: synced before each answer ("step") or later ("interval")
  std::string durability = "step";
  std::string metrics_listen;  // "HOST:PORT" serving Prometheus metrics at GET /metrics; "" = off

  // The listeners' security (tokens: whether auth_tokens_file is set).
  ListenSecurity Security() const;
  // What the daemon's server takes (daemon_server.h).
  ServeSettings Serving() const;
  // Installs the operator log on stderr (log_format.h) with log_format and
  // log_level, for the program `name`; after Validate().
  void SetUpLogging(const std::string& name) const;
  // log_level, log_format, durability, the security and metrics_listen; INVALID_ARGUMENT
  // starting "config: " and naming the key. The listen addresses are each
  // daemon's own check.
  absl::Status Validate() const;
};

// INVALID_ARGUMENT unless `durability` is "step" or "interval", naming it.
absl::Status CheckDurability(const std::string& durability);

// The key table of C (a DaemonConfig): "listen", then `own` (the daemon's
// keys, durability's row among them: its help is the daemon's), then the
// rest of DaemonConfig's keys.
template <typename C>
std::vector<ConfigKey<C>> DaemonConfigKeys(std::initializer_list<ConfigKey<C>> own) {
  static_assert(std::is_base_of_v<DaemonConfig, C>, "C must derive from rpc::DaemonConfig");
  std::vector<ConfigKey<C>> keys = {
      {"listen", &C::listen, 0, 0, "address to serve on, host:port or unix:/path; repeatable"}};
  keys.insert(keys.end(), own);
  keys.insert(
      keys.end(),
      {
          {"log_level", &C::log_level, 0, 0, "trace|debug|info|warn|error|critical|off"},
          {"log_format", &C::log_format, 0, 0, "logfmt (key=value) or json (one object a line)"},
          {"shutdown_grace_s", &C::shutdown_grace_s, 0, 3600,
           "seconds in-flight calls get on SIGTERM/SIGINT"},
          {"tls_cert", &C::tls_cert, 0, 0, "PEM certificate chain: TLS on every TCP address (with tls_key)"},
          {"tls_key", &C::tls_key, 0, 0, "PEM private key of tls_cert"},
          {"tls_client_ca", &C::tls_client_ca, 0, 0,
           "PEM CA: clients must present a certificate it signed (mutual TLS)"},
          {"unix_socket_group", &C::unix_socket_group, 0, 0,
           "group of the Unix sockets (created with mode 0660)"},
          {"auth_tokens_file", &C::auth_tokens_file, 0, 0,
           "tenants, one `NAME SHA256HEX` a line: calls need `authorization: Bearer TOKEN`; re-read on "
           "SIGHUP"},
          {"metrics_listen", &C::metrics_listen, 0, 0,
           "HOST:PORT serving Prometheus metrics at GET /metrics (port 0 picks one); empty: off"},
      });
  return keys;
}

}  // namespace embert::rpc

#endif  // EMBERT_RPC_DAEMON_CONFIG_H_
