#include "embert/rpc/record_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"

namespace embert::rpc {
namespace {

constexpr uint32_t kMagic = 0x53424d45;  // "EMBS" little-endian
constexpr size_t kHeaderBytes = kRecordHeaderBytes;

void PutU32(std::string* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

uint32_t GetU32(const std::string& in, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<unsigned char>(in[at + i])) << (8 * i);
  return v;
}

uint32_t Crc32(const char* bytes, size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  const auto* data = reinterpret_cast<const Bytef*>(bytes);
  while (size > 0) {  // crc32 takes a uInt length
    const uInt n = static_cast<uInt>(std::min<size_t>(size, 1u << 30));
    crc = crc32(crc, data, n);
    data += n;
    size -= n;
  }
  return static_cast<uint32_t>(crc);
}

absl::Status WriteAll(int fd, const std::string& bytes, const std::string& path) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0)
      return absl::InternalError(
          absl::StrCat("state_dir: cannot write '", path, "': ", std::strerror(errno)));
    done += static_cast<size_t>(n);
  }
  return absl::OkStatus();
}

std::string FolderOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, std::max<size_t>(slash, 1));
}

}  // namespace

std::string FrameRecord(const std::string& payload) {
  std::string frame;
  frame.reserve(kHeaderBytes + payload.size());
  PutU32(&frame, kMagic);
  PutU32(&frame, static_cast<uint32_t>(payload.size()));
  PutU32(&frame, Crc32(payload.data(), payload.size()));
  frame += payload;
  return frame;
}

std::vector<std::string> ParseFrames(const std::string& bytes, size_t* good_bytes, std::string* error) {
  std::vector<std::string> payloads;
  size_t at = 0;
  error->clear();
  while (at < bytes.size()) {
    if (bytes.size() - at < kHeaderBytes) {
      *error = absl::StrCat("a torn record header at byte ", at);
      break;
    }
    const uint32_t magic = GetU32(bytes, at), length = GetU32(bytes, at + 4), crc = GetU32(bytes, at + 8);
    if (magic != kMagic) {
      *error = absl::StrCat("no record magic at byte ", at);
      break;
    }
    if (length > kMaxRecordBytes || length > bytes.size() - at - kHeaderBytes) {
      *error = absl::StrCat("a record at byte ", at, " claims ", length, " bytes, ",
                            bytes.size() - at - kHeaderBytes, " follow");
      break;
    }
    if (Crc32(bytes.data() + at + kHeaderBytes, length) != crc) {
      *error = absl::StrCat("the record at byte ", at, " fails its checksum");
      break;
    }
    payloads.push_back(bytes.substr(at + kHeaderBytes, length));
    at += kHeaderBytes + length;
  }
  *good_bytes = at;
  return payloads;
}

absl::Status AppendToFile(const std::string& path, const std::string& bytes, bool sync) {
  struct stat st;
  const bool is_new = stat(path.c_str(), &st) != 0;
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
  if (fd < 0)
    return absl::InternalError(absl::StrCat("state_dir: cannot open '", path, "': ", std::strerror(errno)));
  absl::Status s = WriteAll(fd, bytes, path);
  if (s.ok() && sync && fdatasync(fd) != 0) {
    s = absl::InternalError(absl::StrCat("state_dir: cannot sync '", path, "': ", std::strerror(errno)));
  }
  close(fd);
  if (s.ok() && sync && is_new) SyncPath(FolderOf(path), /*folder=*/true);  // the new file's name, too
  return s;
}

absl::Status ReplaceFile(const std::string& path, const std::string& bytes, bool sync) {
  const std::string tmp = path + ".tmp";
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0)
    return absl::InternalError(absl::StrCat("state_dir: cannot create '", tmp, "': ", std::strerror(errno)));
  absl::Status s = WriteAll(fd, bytes, tmp);
  // unsynced, the rename still replaces the file whole (ext4 and xfs flush a file renamed over another)
  if (s.ok() && sync && fdatasync(fd) != 0) {
    s = absl::InternalError(absl::StrCat("state_dir: cannot sync '", tmp, "': ", std::strerror(errno)));
  }
  close(fd);
  if (s.ok() && rename(tmp.c_str(), path.c_str()) != 0) {
    s = absl::InternalError(absl::StrCat("state_dir: cannot rename '", tmp, "': ", std::strerror(errno)));
  }
  if (!s.ok()) {
    unlink(tmp.c_str());
    return s;
  }
  if (sync) SyncPath(FolderOf(path), /*folder=*/true);
  return absl::OkStatus();
}

std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool SyncPath(const std::string& path, bool folder) {
  const int fd = open(path.c_str(), (folder ? O_RDONLY | O_DIRECTORY : O_WRONLY) | O_CLOEXEC);
  if (fd < 0) return false;
  if (folder) {
    fsync(fd);
  } else {
    fdatasync(fd);
  }
  close(fd);
  return true;
}

}  // namespace embert::rpc
