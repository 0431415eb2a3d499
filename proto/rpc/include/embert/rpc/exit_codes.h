// The exit codes every program of the project shares (docs/operations.md,
// "Exit codes"), and the command-line parse that gives usage errors theirs.
// Header-only; needs CLI11.
#ifndef EMBERT_RPC_EXIT_CODES_H_
#define EMBERT_RPC_EXIT_CODES_H_

#include <optional>

#include "CLI/CLI.hpp"

namespace embert::rpc {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;  // a daemon could not start or a call failed
inline constexpr int kExitUsage = 2;   // an unknown flag, a bad value, a config that does not validate

// Parses argv into `app`. nullopt: go on. Otherwise the program exits with the
// value: 0 after --help or --version (printed on stdout), kExitUsage after a
// usage error (printed on stderr by CLI11), instead of CLI11's own codes.
inline std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  return std::nullopt;
}

}  // namespace embert::rpc

#endif  // EMBERT_RPC_EXIT_CODES_H_
