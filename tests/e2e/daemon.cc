#include "daemon.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"

namespace embert::e2e {
namespace {

// forks and execs argv with stdout/stderr to the given files; everything is prepared before fork()
pid_t Spawn(std::vector<std::string> argv, const std::string& out, const std::string& err) {
  std::vector<char*> cargv;
  for (std::string& a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  int fo = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  int fe = out == err ? fo : open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fo < 0 || fe < 0) return -1;
  pid_t pid = fork();
  if (pid == 0) {
    dup2(fo, 1);
    dup2(fe, 2);
    execv(cargv[0], cargv.data());
    _exit(127);
  }
  close(fo);
  if (fe != fo) close(fe);
  return pid;
}

int WaitFor(pid_t pid, absl::Duration timeout) {
  const absl::Time deadline = absl::Now() + timeout;
  for (;;) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      if (WIFEXITED(status)) return WEXITSTATUS(status);
      if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
      return -1;
    }
    if (absl::Now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
      return -1;
    }
    absl::SleepFor(absl::Milliseconds(5));
  }
}

}  // namespace

std::string FreshDir(const std::string& name) {
  static std::atomic<int> counter{0};
  std::string dir = absl::StrCat("/tmp/embert_e2e_", getpid(), "_", name, "_", counter++);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::string Binary(const std::string& name) { return absl::StrCat(EMBERT_BINARY_DIR, "/bin/", name); }

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

absl::StatusOr<Daemon> Daemon::Start(std::vector<std::string> argv, absl::Duration timeout) {
  Daemon d;
  const std::string dir = FreshDir("daemon");
  const std::string ready = dir + "/ready";
  d.log_path_ = dir + "/log";
  argv.push_back("--ready-file");
  argv.push_back(ready);
  d.pid_ = Spawn(argv, d.log_path_, d.log_path_);
  if (d.pid_ < 0) return absl::InternalError("cannot start " + argv[0]);
  const absl::Time deadline = absl::Now() + timeout;
  while (absl::Now() < deadline) {
    if (std::filesystem::exists(ready)) {
      std::istringstream lines(ReadFile(ready));
      for (std::string line; std::getline(lines, line);) {
        if (!line.empty()) d.addresses_.push_back(line);
      }
      return d;
    }
    int status = 0;
    if (waitpid(d.pid_, &status, WNOHANG) == d.pid_) {
      d.pid_ = -1;
      return absl::InternalError(
          absl::StrCat(argv[0], " exited (status ", status, ") before serving: ", d.Log()));
    }
    absl::SleepFor(absl::Milliseconds(10));
  }
  return absl::DeadlineExceededError(argv[0] + " did not serve in time: " + d.Log());
}

Daemon::Daemon(Daemon&& o) noexcept
    : pid_(o.pid_), log_path_(std::move(o.log_path_)), addresses_(std::move(o.addresses_)) {
  o.pid_ = -1;
}

Daemon& Daemon::operator=(Daemon&& o) noexcept {
  if (this != &o) {
    if (pid_ > 0) Stop(SIGKILL);
    pid_ = o.pid_;
    log_path_ = std::move(o.log_path_);
    addresses_ = std::move(o.addresses_);
    o.pid_ = -1;
  }
  return *this;
}

Daemon::~Daemon() {
  if (pid_ > 0) Stop(SIGKILL);
}

int Daemon::Stop(int signal, absl::Duration timeout) {
  if (pid_ <= 0) return -1;
  kill(pid_, signal);
  const int code = WaitFor(pid_, timeout);
  pid_ = -1;
  return code;
}

std::string Daemon::Log() const { return ReadFile(log_path_); }

CommandResult RunCommand(const std::vector<std::string>& argv, absl::Duration timeout) {
  return Background(argv).Wait(timeout);
}

Background::Background(const std::vector<std::string>& argv) {
  const std::string dir = FreshDir("cmd");
  out_path_ = dir + "/out";
  err_path_ = dir + "/err";
  pid_ = Spawn(argv, out_path_, err_path_);
}

CommandResult Background::Wait(absl::Duration timeout) {
  CommandResult r;
  if (pid_ < 0) return r;
  r.exit_code = WaitFor(pid_, timeout);
  pid_ = -1;
  r.out = ReadFile(out_path_);
  r.err = ReadFile(err_path_);
  return r;
}

}  // namespace embert::e2e
