// Command-line flags from a config table (config_table.h): every key is a
// flag, "--" + its name with '-' for '_' (plus its alias), and a flag given
// on the command line overrides the config file, which overrides the
// defaults. Header-only (templates); needs CLI11.
#ifndef EMBERT_RPC_CONFIG_FLAGS_H_
#define EMBERT_RPC_CONFIG_FLAGS_H_

#include <algorithm>
#include <functional>
#include <span>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "embert/rpc/config_table.h"

namespace embert::rpc {

// What the flags parsed into, and for each flag how to copy its field.
template <typename C>
struct ConfigFlagValues {
  C values;
  std::vector<std::pair<CLI::Option*, std::function<void(const C&, C*)>>> overrides;
};

// The flag of a key: --max-batch for max_batch, with its alias.
template <typename C>
std::string ConfigFlagName(const ConfigKey<C>& k) {
  std::string name = std::string("--") + k.name;
  std::replace(name.begin(), name.end(), '_', '-');
  return k.alias != nullptr ? name + "," + k.alias : name;
}

// Registers one flag per key on `app`, its help ending with C{}'s default;
// `out` must outlive parsing.
template <typename C>
void AddConfigFlags(CLI::App& app, std::span<const ConfigKey<C>> keys, ConfigFlagValues<C>* out) {
  const C defaults;
  for (const ConfigKey<C>& k : keys) {
    std::visit(
        [&](auto field) {
          const std::string shown = ConfigValue(defaults, k).dump();
          CLI::Option* opt = app.add_option(
              ConfigFlagName(k), out->values.*field,
              absl::StrCat(k.help, shown == "\"\"" || shown == "[]" ? "" : " (default " + shown + ")"));
          out->overrides.emplace_back(opt, [field](const C& from, C* to) { to->*field = from.*field; });
        },
        k.field);
  }
}

// The defaults, then `config_file` when not empty, then the flags given.
template <typename C>
absl::StatusOr<C> MergeConfigFlags(const std::string& config_file, std::span<const ConfigKey<C>> keys,
                                   const ConfigFlagValues<C>& flags) {
  C config;
  if (!config_file.empty()) {
    absl::StatusOr<C> c = LoadConfigFile(config_file, keys, C{});
    if (!c.ok()) return c.status();
    config = *std::move(c);
  }
  for (const auto& [opt, copy] : flags.overrides) {
    if (opt->count() > 0) copy(flags.values, &config);
  }
  return config;
}

}  // namespace embert::rpc

#endif  // EMBERT_RPC_CONFIG_FLAGS_H_
