// A shell command of the test's own making, run to its end, with what it
// printed: the one way the tests run the project's binaries and the
// system's tools and read their output. Add " 2>&1" to read stderr too.
#pragma once

#include <cstdio>
#include <string>

namespace dtracer::test {

struct CommandOutput {
  int status = -1;  // pclose's wait status (0: exited with 0); -1 if it could not start
  std::string output;
};

inline CommandOutput run_command(const std::string& command) {
  CommandOutput out;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return out;
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) out.output.append(buffer, n);
  out.status = pclose(pipe);
  return out;
}

}  // namespace dtracer::test
