// The exit codes every program of the project shares (docs/operations.md,
// "Exit codes").
#ifndef EMBERT_RPC_EXIT_CODES_H_
#define EMBERT_RPC_EXIT_CODES_H_

namespace embert::rpc {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed =
    1;                                // a daemon could not start (model, renderer, listener) or a call failed
inline constexpr int kExitUsage = 2;  // an unknown flag, a bad value, a config that does not validate
inline constexpr int kExitUnanswered = 3;  // a daemon's shutdown grace ran out with calls unanswered

}  // namespace embert::rpc

#endif  // EMBERT_RPC_EXIT_CODES_H_
