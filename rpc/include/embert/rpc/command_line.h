// The command-line parse every program shares: usage errors get the project's
// exit code (exit_codes.h), not CLI11's own; and the main() wrapper that
// turns off abseil's Mutex deadlock detection and reports an escaped
// exception. Header-only; needs CLI11 and absl::synchronization.
#ifndef EMBERT_RPC_COMMAND_LINE_H_
#define EMBERT_RPC_COMMAND_LINE_H_

#include <cstdio>
#include <exception>
#include <optional>

#include "CLI/CLI.hpp"
#include "absl/synchronization/mutex.h"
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

// Turns off abseil's Mutex deadlock detection for the whole process. Debian's
// abseil is built without NDEBUG, so the detection is on in every program
// that links it: each lock of any absl::Mutex (gRPC's per-call and
// per-connection ones too) then goes through one process-wide graph of every
// mutex ever locked, held in memory that is never given back (1.4 MB after 256
// sessions in embertd, docs/benchmarks.md, Soak), and a lock-order inversion
// that could deadlock aborts the process. Release builds of abseil leave it
// off; the tests, which do not go through RunMain, keep it.
inline void TurnOffMutexDeadlockDetection() {
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
}

// Runs a program's `body` as its main(), after TurnOffMutexDeadlockDetection
// (before any thread starts or any Mutex is locked): an exception that
// escapes it is a programming error (e.g. a flag registered twice), printed on
// stderr as "PROGRAM: what" with kExitFailed, not an abort.
inline int RunMain(const char* program, int (*body)(int, char**), int argc, char** argv) {
  TurnOffMutexDeadlockDetection();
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
