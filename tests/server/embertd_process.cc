#include "embertd_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"

namespace embert::server::testing {

std::string FreshDir(const std::string& name) {
  static std::atomic<int> counter{0};
  std::string dir =
      absl::StrCat(::testing::TempDir(), "/embert_server_", getpid(), "_", name, "_", counter++);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

absl::StatusOr<std::string> RandomModelDir(const std::string& size, int seed, const std::string& action_bias,
                                           const std::string& tag_classes, const std::string& tag_targets) {
  // shared by every test process of this build tree: written once, then renamed into
  // place; the name changes when the generator's sources change
  int64_t stamp = 0;
  for (const char* f :
       {"make_random_model.py", "model_folder.py", "model.py", "config.py", "safetensors_io.py"}) {
    std::error_code ec;
    auto t = std::filesystem::last_write_time(std::string(EMBERT_SOURCE_DIR) + "/train/embert/" + f, ec);
    if (!ec) stamp ^= static_cast<int64_t>(t.time_since_epoch().count());
  }
  std::string bias_name = action_bias.empty() ? "" : "_bias_" + action_bias;
  if (!tag_classes.empty()) absl::StrAppend(&bias_name, "_tags_", tag_classes, "_targets_", tag_targets);
  std::replace(bias_name.begin(), bias_name.end(), '=', '_');
  std::replace(bias_name.begin(), bias_name.end(), ',', '-');
  std::replace(bias_name.begin(), bias_name.end(), ';', '-');
  std::string dir = absl::StrCat(EMBERT_BINARY_DIR, "/test_models/", size, "_seed", seed, bias_name, "_",
                                 static_cast<uint64_t>(stamp) % 1000000007);
  if (std::filesystem::exists(dir + "/config.json")) return dir;
  std::filesystem::create_directories(std::string(EMBERT_BINARY_DIR) + "/test_models");
  std::string tmp = absl::StrCat(dir, ".tmp", getpid());
  std::filesystem::remove_all(tmp);
  std::string targets_flags;
  for (absl::string_view t : absl::StrSplit(tag_targets, ';', absl::SkipEmpty())) {
    absl::StrAppend(&targets_flags, " --tag-targets ", t);
  }
  std::string cmd = absl::StrCat(EMBERT_SOURCE_DIR, "/scripts/make-random-model ", tmp, " --size ", size,
                                 " --seed ", seed, action_bias.empty() ? "" : " --action-bias " + action_bias,
                                 tag_classes.empty() ? "" : " --tag-classes " + tag_classes, targets_flags,
                                 " > ", tmp, ".log 2>&1");
  if (std::system(cmd.c_str()) != 0) {
    return absl::InternalError(absl::StrCat("'", cmd, "' failed"));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, dir, ec);
  // another process may have won the race; its folder is identical (same seed)
  if (ec) std::filesystem::remove_all(tmp);
  std::filesystem::remove(tmp + ".log", ec);
  if (!std::filesystem::exists(dir + "/config.json")) {
    return absl::InternalError("random model folder missing after creation: " + dir);
  }
  return dir;
}

absl::StatusOr<EmbertdProcess> EmbertdProcess::Start(const std::vector<std::string>& args,
                                                     absl::Duration timeout) {
  EmbertdProcess p;
  std::string dir = FreshDir("embertd");
  std::string ready = dir + "/ready";
  p.log_path_ = dir + "/stderr.log";
  std::vector<std::string> argv = {std::string(EMBERT_BINARY_DIR) + "/bin/embertd"};
  argv.insert(argv.end(), args.begin(), args.end());
  argv.push_back("--ready-file");
  argv.push_back(ready);
  // everything the child needs is prepared before fork(): it may only exec
  std::vector<char*> cargv;
  for (std::string& a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  int fd = open(p.log_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return absl::InternalError("cannot open " + p.log_path_);
  pid_t pid = fork();
  if (pid < 0) return absl::InternalError("fork failed");
  if (pid == 0) {
    // the server dies with the test process, even if the test crashes
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    dup2(fd, 2);
    dup2(fd, 1);
    execv(cargv[0], cargv.data());
    _exit(127);
  }
  close(fd);
  p.pid_ = pid;
  absl::Time deadline = absl::Now() + timeout;
  while (absl::Now() < deadline) {
    std::ifstream in(ready);
    if (in) {
      std::string line;
      while (std::getline(in, line)) {
        if (!line.empty()) p.addresses_.push_back(line);
      }
      return p;
    }
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      p.pid_ = -1;
      return absl::InternalError(
          absl::StrCat("embertd exited (status ", status, ") before serving: ", p.Log()));
    }
    absl::SleepFor(absl::Milliseconds(10));
  }
  return absl::DeadlineExceededError("embertd did not serve in time: " + p.Log());
}

EmbertdProcess::EmbertdProcess(EmbertdProcess&& o) noexcept
    : pid_(o.pid_), log_path_(std::move(o.log_path_)), addresses_(std::move(o.addresses_)) {
  o.pid_ = -1;
}

EmbertdProcess::~EmbertdProcess() {
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
}

int EmbertdProcess::Stop(int signal, absl::Duration timeout) {
  Signal(signal);
  return Wait(timeout);
}

void EmbertdProcess::Signal(int signal) const {
  if (pid_ > 0) kill(pid_, signal);
}

int EmbertdProcess::Wait(absl::Duration timeout) {
  if (pid_ <= 0) return -1;
  absl::Time deadline = absl::Now() + timeout;
  while (absl::Now() < deadline) {
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      if (WIFEXITED(status)) return WEXITSTATUS(status);
      if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
      return -1;
    }
    absl::SleepFor(absl::Milliseconds(5));
  }
  return -1;
}

std::string EmbertdProcess::Log() const {
  std::ifstream in(log_path_);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace embert::server::testing
