// `--local-clients K`: the server starts K dtracer_client processes on
// loopback itself, and reaps them when it is done.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace dtracer {

class LocalClients {
 public:
  // Starts `count` copies of `client_exe HOST PORT [--token T]`.
  LocalClients(const std::filesystem::path& client_exe, uint16_t port, uint32_t count,
               const std::string& token);
  ~LocalClients();  // waits for them (they exit on QUIT); kills stragglers
  LocalClients(const LocalClients&) = delete;
  LocalClients& operator=(const LocalClients&) = delete;

  pid_t pid(size_t i) const { return children_.at(i); }

  size_t count() const { return children_.size(); }
  // How many have exited (crashed, refused, or done).
  size_t exited();
  // How each one that exited ended, e.g. "local client 2 (pid 81) was killed
  // by signal 9 (Killed)"; "; " between them.
  std::string exits() const;

  // The dtracer_client beside the running executable.
  static std::filesystem::path default_client_exe();

 private:
  std::vector<pid_t> children_;
  std::vector<std::optional<int>> status_;  // waitpid's, once reaped
};

}  // namespace dtracer
