// Append-only files of checksummed records, for what the daemons keep in
// their state_dir (embertd's sessions, embert-sim's episodes):
//
//   u32 magic "EMBS" | u32 payload length | u32 CRC-32 of the payload | payload
//
// (little-endian). A reader takes the records in order up to the first torn
// or corrupt one, so a crash in the middle of an append loses that record only.
#ifndef EMBERT_RPC_RECORD_LOG_H_
#define EMBERT_RPC_RECORD_LOG_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace embert::rpc {

// A frame longer than this is corrupt (what the daemons keep is far smaller).
inline constexpr uint32_t kMaxRecordBytes = 1u << 30;
inline constexpr size_t kRecordHeaderBytes = 12;

std::string FrameRecord(const std::string& payload);

// The payloads of the good records at the start of `bytes`; *good_bytes how
// far they reach, *error why reading stopped before the end ("" if it did not).
std::vector<std::string> ParseFrames(const std::string& bytes, size_t* good_bytes, std::string* error);

// Appends `bytes` to `path` (created 0600), fdatasync'ed when `sync`, the
// folder too when the file is new. INTERNAL naming the file on an error.
absl::Status AppendToFile(const std::string& path, const std::string& bytes, bool sync);

// Makes `bytes` the whole of `path`: a temporary file, renamed over it (with
// `sync`: fdatasync'ed first, and the folder after).
absl::Status ReplaceFile(const std::string& path, const std::string& bytes, bool sync);

// The file's bytes ("" when it cannot be read).
std::string ReadFileBytes(const std::string& path);

// fsync of a file's data or of a folder; false when it cannot be opened.
bool SyncPath(const std::string& path, bool folder = false);

}  // namespace embert::rpc

#endif  // EMBERT_RPC_RECORD_LOG_H_
