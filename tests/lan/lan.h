// A LAN on this machine for tests and benchmarks: network namespaces, one
// for the server and one per client node, each node joined to the server by
// its own veth pair; links can be capped with tc tbf (netem is not there)
// and taken down. Programs run inside with `ip netns exec`. Everything is
// removed by the destructors, and namespaces left by a killed test run are
// removed by the next one.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

namespace dtracer::test {

class Lan {
 public:
  // Empty when this process can build a LAN; otherwise why not (not root,
  // no `ip` or `tc`, namespaces refused, no tbf), for GTEST_SKIP.
  static std::string unavailable();

  // The server's namespace and `nodes` node namespaces, linked and up.
  // Throws std::runtime_error naming the command that failed.
  explicit Lan(size_t nodes);
  ~Lan();
  Lan(const Lan&) = delete;
  Lan& operator=(const Lan&) = delete;

  const std::string& server_namespace() const { return server_; }
  const std::string& node_namespace(size_t node) const { return nodes_.at(node); }
  // The server's address as `node` reaches it (its own link's subnet).
  std::string server_address(size_t node) const;
  std::string node_address(size_t node) const;  // as the server sees `node`

  // Caps both directions of `node`'s link at `rate` (tc syntax: "2mbit").
  void cap(size_t node, const std::string& rate);
  // Takes `node`'s end of its link down or up again (a pulled cable).
  void set_link(size_t node, bool up);

 private:
  void remove();  // the namespaces made so far, and what runs in them

  std::string server_;
  std::vector<std::string> nodes_;
};

// A program run in a namespace, stdout and stderr into a file of its own.
// The destructor kills it (SIGKILL) if it is still running.
class NetnsProcess {
 public:
  NetnsProcess(const std::string& netns, const std::vector<std::string>& argv,
               const std::filesystem::path& log);
  ~NetnsProcess();
  NetnsProcess(const NetnsProcess&) = delete;
  NetnsProcess& operator=(const NetnsProcess&) = delete;

  void signal(int number);
  // The wait status once it exited, or -1 after `bound` (then it is killed).
  int wait(std::chrono::seconds bound);
  std::string log() const;  // what it has written so far
  // Waits until its log holds `text` at least `count` times; false after
  // `bound` or when it exited first.
  bool wait_for_log(const std::string& text, size_t count, std::chrono::seconds bound);

 private:
  bool exited();  // reaps it (keeping its status) once it has exited

  pid_t pid_ = -1;
  bool reaped_ = false;
  int status_ = 0;
  std::filesystem::path log_;
};

}  // namespace dtracer::test
