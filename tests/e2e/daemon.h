// Test helpers: the project's programs as child processes — daemons that
// write a --ready-file once serving, and one-shot commands with their output.
#ifndef EMBERT_TESTS_E2E_DAEMON_H_
#define EMBERT_TESTS_E2E_DAEMON_H_

#include <sys/types.h>

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace embert::e2e {

// A fresh, empty folder under /tmp (short, so that Unix socket paths fit).
std::string FreshDir(const std::string& name);

// build/bin/<name>
std::string Binary(const std::string& name);

class Daemon {
 public:
  // Runs `argv` (argv[0] a path) plus --ready-file and waits until the file
  // appears, the child exits or `timeout` passes.
  static absl::StatusOr<Daemon> Start(std::vector<std::string> argv,
                                      absl::Duration timeout = absl::Seconds(30));
  Daemon(Daemon&& other) noexcept;
  Daemon& operator=(Daemon&& other) noexcept;
  ~Daemon();  // SIGKILL if still running

  // Sends `signal` and waits: exit status, 128 + n if killed by n, -1 on timeout.
  int Stop(int signal, absl::Duration timeout = absl::Seconds(30));
  std::string Log() const;  // stdout + stderr so far
  pid_t pid() const { return pid_; }
  // The addresses its ready file lists (TCP ports resolved), in --listen order.
  const std::vector<std::string>& addresses() const { return addresses_; }

 private:
  Daemon() = default;
  pid_t pid_ = -1;
  std::string log_path_;
  std::vector<std::string> addresses_;
};

struct CommandResult {
  int exit_code = -1;  // 128 + n if killed by signal n
  std::string out, err;
};

// Runs `argv` to completion (killed after `timeout`).
CommandResult RunCommand(const std::vector<std::string>& argv, absl::Duration timeout = absl::Seconds(120));

// Starts `argv` in the background; Wait() collects it.
class Background {
 public:
  explicit Background(const std::vector<std::string>& argv);
  CommandResult Wait(absl::Duration timeout = absl::Seconds(120));

 private:
  pid_t pid_ = -1;
  std::string out_path_, err_path_;
};

std::string ReadFile(const std::string& path);

}  // namespace embert::e2e

#endif  // EMBERT_TESTS_E2E_DAEMON_H_
