// Moves an MP4's index (the moov box) in front of its media data, as
// `ffmpeg -movflags +faststart` does, so that a browser plays the file while
// it downloads. The streams are copied, not re-encoded (libavformat).
#ifndef EMBERT_CLIENT_MP4_FASTSTART_H_
#define EMBERT_CLIENT_MP4_FASTSTART_H_

#include <string>

#include "absl/status/status.h"

namespace embert::client {

// Writes `in`'s streams to `out` (an MP4, moov first). `out` may not be `in`.
// INTERNAL naming the file and libavformat's message on error; a partial
// `out` is removed.
absl::Status RemuxFaststart(const std::string& in, const std::string& out);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_MP4_FASTSTART_H_
