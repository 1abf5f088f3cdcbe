// What loading a scene tells its user besides the scene itself.
#pragma once

#include <string>
#include <vector>

namespace dtracer {

// Things the user should know about a scene that loaded anyway.
struct LoadReport {
  std::vector<std::string> warnings;
};

}  // namespace dtracer
