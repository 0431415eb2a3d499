// What every fuzz target in tests/fuzz defines, and what they share.
//
// A target is one LLVMFuzzerTestOneInput (libFuzzer's interface): it feeds
// the bytes to one parser of untrusted input and returns 0. A crash, a
// sanitizer report or a FUZZ_CHECK that fails is a finding. Under EMBERT_FUZZ
// (clang) libFuzzer's own main drives it; otherwise replay_main.cc runs the
// seed corpus and deterministic mutations of it (cmake/Fuzz.cmake).
#ifndef EMBERT_TESTS_FUZZ_FUZZ_TARGET_H_
#define EMBERT_TESTS_FUZZ_FUZZ_TARGET_H_

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
// Optional: called once before the first input (servers start, models load).
extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv);

// aborts (a finding) with the message when `cond` is false
#define FUZZ_CHECK(cond, ...)                                                              \
  do {                                                                                     \
    if (!(cond)) {                                                                         \
      std::fprintf(stderr, "FUZZ_CHECK failed at %s:%d: %s: ", __FILE__, __LINE__, #cond); \
      std::fprintf(stderr, __VA_ARGS__);                                                   \
      std::fputc('\n', stderr);                                                            \
      std::abort();                                                                        \
    }                                                                                      \
  } while (0)

namespace embert::fuzz {

// One call of a service target's input: which method, and the request bytes.
struct FramedCall {
  uint8_t method = 0;
  std::string bytes;
};

// A service target's input is a sequence of calls, each
//   u8 method | u16 little-endian length | length bytes
// (a length past the end takes what is left). At most `max_calls` are read.
std::vector<FramedCall> SplitCalls(const uint8_t* data, size_t size, size_t max_calls);
// The bytes of `calls` in that format (what the seed corpus files hold).
std::string JoinCalls(const std::vector<FramedCall>& calls);

// Every occurrence of `from` in *s becomes `to`.
void ReplaceAll(std::string* s, const std::string& from, const std::string& to);

// A fresh, empty folder under $TMPDIR for this process (removed at exit).
std::string ScratchDir(const std::string& name);

// Writes `bytes` as the whole of `path`; false on an error.
bool WriteFileBytes(const std::string& path, const std::string& bytes);

// The tiny random model folder the service targets load: $EMBERT_FUZZ_MODEL_DIR
// when set, else <build>/fuzz_model, made once by scripts/make-random-model.
// Exits with a message when it cannot be made.
std::string FuzzModelDir();

// The record-log frames of `bytes` with each checksum recomputed (a frame
// whose header fits keeps its length), so that a target also explores what
// lies behind the CRC check.
std::string WithFixedChecksums(std::string bytes);
// A log target's two readings of its input: as written, and WithFixedChecksums.
std::vector<std::string> AsWrittenAndChecksummed(const uint8_t* data, size_t size);

// Whether EMBERT_FUZZ_EXPECT_ACCEPTED is set: the seed-corpus test sets it,
// and the targets then also check that the seeds are taken as they were
// meant (the first tenant's calls answered OK, a log restored), or the
// fuzzer would explore nothing.
bool ExpectAccepted();

// Silences spdlog (the daemons' event lines) for the fuzzing run.
void QuietLogs();

}  // namespace embert::fuzz

#endif  // EMBERT_TESTS_FUZZ_FUZZ_TARGET_H_
