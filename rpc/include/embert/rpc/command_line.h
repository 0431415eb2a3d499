// The command-line parse every program shares: usage errors get the project's
// exit code (exit_codes.h), not CLI11's own; and the main() wrapper that
// reports an escaped exception. Header-only; needs CLI11.
#ifndef EMBERT_RPC_COMMAND_LINE_H_
#define EMBERT_RPC_COMMAND_LINE_H_

#include <cstdio>
#include <exception>
#include <optional>

#include "CLI/CLI.hpp"
#include "embert/rpc/exit_codes.h"

namespace embert::rpc {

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

// Runs a program's `body` as its main(): an exception that escapes it is a
// programming error (e.g. a flag registered twice), printed on stderr as
// "PROGRAM: what" with kExitFailed, not an abort.
inline int RunMain(const char* program, int (*body)(int, char**), int argc, char** argv) {
  try {
    return body(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: an unknown exception\n", program);
  }
  return kExitFailed;
}

}  // namespace embert::rpc

#endif  // EMBERT_RPC_COMMAND_LINE_H_
