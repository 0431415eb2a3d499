// Fuzz target for the state_dir's framed records (rpc/record_log.h), as
// written and with every checksum made right: the good records, framed again,
// are exactly the bytes they were read from.
#include "embert/rpc/record_log.h"
#include "fuzz_target.h"

namespace {

void Check(const std::string& bytes) {
  size_t good = 0;
  std::string error;
  const std::vector<std::string> payloads = embert::rpc::ParseFrames(bytes, &good, &error);
  FUZZ_CHECK(good <= bytes.size(), "good_bytes %zu past the end %zu", good, bytes.size());
  FUZZ_CHECK(error.empty() == (good == bytes.size()), "error \"%s\" with %zu of %zu bytes good",
             error.c_str(), good, bytes.size());
  std::string framed;
  for (const std::string& p : payloads) framed += embert::rpc::FrameRecord(p);
  FUZZ_CHECK(framed == bytes.substr(0, good), "%zu records do not frame back to their %zu bytes",
             payloads.size(), good);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (const std::string& bytes : embert::fuzz::AsWrittenAndChecksummed(data, size)) Check(bytes);
  return 0;
}
