// `--local-clients K`: the server starts K dtracer_client processes on
// loopback itself, and reaps them when it is done.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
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

  // How many have exited (crashed, refused, or done).
  size_t exited();

  // The dtracer_client beside the running executable.
  static std::filesystem::path default_client_exe();

 private:
  std::vector<pid_t> children_;
  std::vector<bool> reaped_;
};

}  // namespace dtracer
