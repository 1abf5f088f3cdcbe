#include "tests/lan/lan.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "tests/support/command.h"

extern char** environ;

namespace dtracer::test {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

// Every namespace of ours is "dtlan-<pid>-<n>-<role>": the pid says whether
// its owner is still alive.
const std::string kPrefix = "dtlan-";

using Outcome = CommandOutput;  // output: stdout and stderr

// Our own commands only (names and addresses we made), so a shell line is safe.
Outcome run(const std::string& command) {
  Outcome out = run_command(command + " 2>&1");
  while (!out.output.empty() && std::isspace(static_cast<unsigned char>(out.output.back()))) {
    out.output.pop_back();
  }
  return out;
}

bool succeeded(const Outcome& o) {
  return WIFEXITED(o.status) && WEXITSTATUS(o.status) == 0;
}

void must(const std::string& command) {
  const Outcome o = run(command);
  if (!succeeded(o)) throw std::runtime_error("LAN set-up: `" + command + "` failed: " + o.output);
}

// Kills what still runs in `netns` (programs of a test that was killed
// itself) and deletes it; its veth ends go with it.
void remove_namespace(const std::string& netns) {
  std::istringstream pids(run("ip netns pids " + netns).output);
  for (pid_t pid; pids >> pid;) kill(pid, SIGKILL);
  run("ip netns del " + netns);
}

// Namespaces of ours whose owning process is gone (a test run killed
// before its destructors ran).
void remove_stale_namespaces() {
  std::error_code error;
  for (const auto& entry : fs::directory_iterator("/run/netns", error)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(kPrefix, 0) != 0) continue;
    const pid_t owner = static_cast<pid_t>(std::atoi(name.c_str() + kPrefix.size()));
    if (owner <= 0 || owner == getpid()) continue;
    if (kill(owner, 0) == -1 && errno == ESRCH) remove_namespace(name);
  }
}

std::string unique_prefix() {
  static std::atomic<int> count{0};
  return kPrefix + std::to_string(getpid()) + "-" + std::to_string(count++);
}

// Node n's link is 198.18.(n+1).0/24 (RFC 2544's benchmarking range, never
// routed): the server end .1, the node end .2.
std::string subnet(size_t node) {
  return "198.18." + std::to_string(node + 1) + ".";
}

// The server's end of node n's link (the node's end is its eth0).
std::string server_end(size_t node) {
  return std::string("n").append(std::to_string(node));
}

std::string probe_unavailable() {
  if (geteuid() != 0)
    return "network namespaces need root (run the suite as root for the LAN tests)";
  if (!succeeded(run("ip -V"))) return "no `ip` command (iproute2)";
  if (!succeeded(run("tc -V"))) return "no `tc` command (iproute2)";
  remove_stale_namespaces();
  const std::string probe = unique_prefix() + "-probe";
  const Outcome added = run("ip netns add " + probe);
  if (!succeeded(added)) return "cannot create a network namespace: " + added.output;
  const Outcome tbf =
      run("tc -n " + probe + " qdisc add dev lo root tbf rate 1mbit burst 16kb latency 100ms");
  remove_namespace(probe);
  if (!succeeded(tbf)) return "no tc tbf (sch_tbf) in a namespace: " + tbf.output;
  return "";
}

}  // namespace

std::string Lan::unavailable() {
  static const std::string why = probe_unavailable();
  return why;
}

Lan::Lan(size_t nodes) {
  remove_stale_namespaces();
  const std::string prefix = unique_prefix();
  server_ = prefix + "-s";
  try {
    must("ip netns add " + server_);
    must("ip -n " + server_ + " link set lo up");
    for (size_t n = 0; n < nodes; ++n) {
      const std::string node = prefix + "-n" + std::to_string(n);
      must("ip netns add " + node);
      nodes_.push_back(node);
      must("ip -n " + server_ + " link add " + server_end(n) + " type veth peer name eth0 netns " +
           node);
      must("ip -n " + server_ + " addr add " + subnet(n) + "1/24 dev " + server_end(n));
      must("ip -n " + node + " addr add " + subnet(n) + "2/24 dev eth0");
      must("ip -n " + server_ + " link set " + server_end(n) + " up");
      must("ip -n " + node + " link set eth0 up");
      must("ip -n " + node + " link set lo up");
    }
  } catch (...) {
    remove();
    throw;
  }
}

Lan::~Lan() {
  remove();
}

void Lan::remove() {
  for (const std::string& node : nodes_) remove_namespace(node);
  nodes_.clear();
  if (!server_.empty()) remove_namespace(server_);
  server_.clear();
}

std::string Lan::server_address(size_t node) const {
  return subnet(node) + "1";
}

std::string Lan::node_address(size_t node) const {
  return subnet(node) + "2";
}

void Lan::cap(size_t node, const std::string& rate) {
  // A queue of 100 ms at the rate plus one burst; the burst is at least a
  // few full frames, so TCP keeps the link busy.
  const std::string tbf = " root tbf rate " + rate + " burst 16kb latency 100ms";
  must("tc -n " + server_ + " qdisc replace dev " + server_end(node) + tbf);
  must("tc -n " + nodes_.at(node) + " qdisc replace dev eth0" + tbf);
}

void Lan::set_link(size_t node, bool up) {
  must("ip -n " + nodes_.at(node) + " link set eth0 " + (up ? "up" : "down"));
}

NetnsProcess::NetnsProcess(const std::string& netns, const std::vector<std::string>& argv,
                           const fs::path& log)
    : log_(log) {
  std::vector<std::string> args = {"ip", "netns", "exec", netns};
  args.insert(args.end(), argv.begin(), argv.end());
  std::vector<char*> pointers;
  for (std::string& a : args) pointers.push_back(a.data());
  pointers.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&files, STDOUT_FILENO, STDERR_FILENO);
  // `ip netns exec` enters the namespace and execs the program: pid_ is the program.
  const int error = posix_spawnp(&pid_, "ip", &files, nullptr, pointers.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  if (error != 0) {
    throw std::runtime_error("cannot start `ip netns exec " + netns + "`: " + std::strerror(error));
  }
}

NetnsProcess::~NetnsProcess() {
  if (exited()) return;
  kill(pid_, SIGKILL);
  waitpid(pid_, &status_, 0);
}

bool NetnsProcess::exited() {
  if (!reaped_ && waitpid(pid_, &status_, WNOHANG) == pid_) reaped_ = true;
  return reaped_;
}

void NetnsProcess::signal(int number) {
  if (!exited()) kill(pid_, number);
}

int NetnsProcess::wait(std::chrono::seconds bound) {
  const auto deadline = std::chrono::steady_clock::now() + bound;
  while (!exited()) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status_, 0);
      reaped_ = true;
      return -1;
    }
    std::this_thread::sleep_for(10ms);
  }
  return status_;
}

std::string NetnsProcess::log() const {
  std::ifstream in(log_);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

bool NetnsProcess::wait_for_log(const std::string& text, size_t count, std::chrono::seconds bound) {
  const auto deadline = std::chrono::steady_clock::now() + bound;
  auto found = [&] {
    const std::string now = log();
    size_t n = 0;
    for (size_t at = now.find(text); at != std::string::npos; at = now.find(text, at + 1)) ++n;
    return n >= count;
  };
  while (std::chrono::steady_clock::now() < deadline) {
    const bool gone = exited();  // before reading: what it wrote before exiting counts
    if (found()) return true;
    if (gone) return false;
    std::this_thread::sleep_for(20ms);
  }
  return found();
}

}  // namespace dtracer::test
