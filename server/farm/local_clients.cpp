#include "server/farm/local_clients.h"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace dtracer {

LocalClients::LocalClients(const std::filesystem::path& client_exe, uint16_t port,
                           uint32_t count, const std::string& token) {
  std::vector<std::string> args = {client_exe.string(), "127.0.0.1", std::to_string(port)};
  // The token goes by environment, not argv, so `ps` does not show it.
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) env.emplace_back(*e);
  if (!token.empty()) env.push_back("DTRACER_TOKEN=" + token);
  std::vector<char*> argv, envp;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  for (uint32_t i = 0; i < count; ++i) {
    pid_t pid = 0;
    const int error = posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), envp.data());
    if (error != 0) {
      throw std::runtime_error("cannot start " + args[0] + ": " + std::strerror(error));
    }
    children_.push_back(pid);
    status_.emplace_back();
  }
}

size_t LocalClients::exited() {
  size_t count = 0;
  for (size_t i = 0; i < children_.size(); ++i) {
    int status = 0;
    if (!status_[i] && waitpid(children_[i], &status, WNOHANG) == children_[i]) status_[i] = status;
    count += status_[i] ? 1 : 0;
  }
  return count;
}

std::string LocalClients::exits() const {
  std::string text;
  for (size_t i = 0; i < children_.size(); ++i) {
    if (!status_[i]) continue;
    if (!text.empty()) text += "; ";
    text += "local client " + std::to_string(i + 1) + " (pid " + std::to_string(children_[i]) + ")";
    const int status = *status_[i];
    if (WIFSIGNALED(status)) {
      text += " was killed by signal " + std::to_string(WTERMSIG(status)) + " (" +
              strsignal(WTERMSIG(status)) + ")";
    } else {
      text += " exited with status " + std::to_string(WEXITSTATUS(status));
    }
  }
  return text;
}

LocalClients::~LocalClients() {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  for (size_t i = 0; i < children_.size(); ++i) {
    if (status_[i]) continue;
    const pid_t pid = children_[i];
    int status = 0;
    while (waitpid(pid, &status, WNOHANG) == 0) {
      if (Clock::now() > deadline) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
}

std::filesystem::path LocalClients::default_client_exe() {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path() / "dtracer_client";
}

}  // namespace dtracer
