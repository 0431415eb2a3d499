#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "embert/rpc/record_log.h"
#include "fuzz_target.h"
#include "spdlog/spdlog.h"

namespace embert::fuzz {

std::vector<FramedCall> SplitCalls(const uint8_t* data, size_t size, size_t max_calls) {
  std::vector<FramedCall> calls;
  size_t at = 0;
  while (at < size && calls.size() < max_calls) {
    FramedCall c;
    c.method = data[at++];
    size_t n = 0;
    if (at < size) n = data[at++];
    if (at < size) n |= static_cast<size_t>(data[at++]) << 8;
    n = std::min(n, size - at);
    c.bytes.assign(reinterpret_cast<const char*>(data + at), n);
    at += n;
    calls.push_back(std::move(c));
  }
  return calls;
}

std::string JoinCalls(const std::vector<FramedCall>& calls) {
  std::string out;
  for (const FramedCall& c : calls) {
    const size_t n = std::min<size_t>(c.bytes.size(), 0xffff);
    out.push_back(static_cast<char>(c.method));
    out.push_back(static_cast<char>(n & 0xff));
    out.push_back(static_cast<char>(n >> 8));
    out.append(c.bytes, 0, n);
  }
  return out;
}

void ReplaceAll(std::string* s, const std::string& from, const std::string& to) {
  if (from.empty()) return;
  for (size_t at = s->find(from); at != std::string::npos; at = s->find(from, at + to.size())) {
    s->replace(at, from.size(), to);
  }
}

std::string ScratchDir(const std::string& name) {
  static std::vector<std::string>* made = [] {
    auto* v = new std::vector<std::string>;
    std::atexit([] {
      std::error_code ec;
      for (const std::string& d : *made) std::filesystem::remove_all(d, ec);
    });
    return v;
  }();
  const char* tmp = std::getenv("TMPDIR");
  const std::string dir =
      absl::StrCat(tmp != nullptr && tmp[0] != '\0' ? tmp : "/tmp", "/embert-fuzz-", getpid(), "-", name);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir, ec);
  made->push_back(dir);
  return dir;
}

bool WriteFileBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

std::string FuzzModelDir() {
  const char* env = std::getenv("EMBERT_FUZZ_MODEL_DIR");
  if (env != nullptr && env[0] != '\0') return env;
  const std::string dir = std::string(EMBERT_BINARY_DIR) + "/fuzz_model";
  if (std::filesystem::exists(dir + "/config.json")) return dir;
  // written beside, then renamed into place: parallel targets may race
  const std::string tmp = absl::StrCat(dir, ".tmp", getpid());
  const std::string cmd = absl::StrCat(EMBERT_SOURCE_DIR, "/scripts/make-random-model ", tmp,
                                       " --size tiny --seed 0 > /dev/null");
  std::error_code ec;
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "fuzz: '%s' failed\n", cmd.c_str());
    std::exit(1);
  }
  std::filesystem::rename(tmp, dir, ec);
  if (ec) std::filesystem::remove_all(tmp, ec);
  return dir;
}

std::string WithFixedChecksums(std::string bytes) {
  size_t at = 0;
  while (bytes.size() - at >= rpc::kRecordHeaderBytes) {
    uint32_t n = 0;
    std::memcpy(&n, bytes.data() + at + 4, 4);  // little-endian, as on x86-64
    if (n > bytes.size() - at - rpc::kRecordHeaderBytes) break;
    const std::string frame = rpc::FrameRecord(bytes.substr(at + rpc::kRecordHeaderBytes, n));
    bytes.replace(at, rpc::kRecordHeaderBytes, frame, 0, rpc::kRecordHeaderBytes);
    at += rpc::kRecordHeaderBytes + n;
  }
  return bytes;
}

bool ExpectAccepted() {
  static const bool expect = std::getenv("EMBERT_FUZZ_EXPECT_ACCEPTED") != nullptr;
  return expect;
}

std::vector<std::string> AsWrittenAndChecksummed(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  std::string fixed = WithFixedChecksums(bytes);
  return {std::move(bytes), std::move(fixed)};
}

void QuietLogs() { spdlog::set_level(spdlog::level::off); }

}  // namespace embert::fuzz
