// Errors caused by bad input. The message names the place (file:line, byte
// offset, peer) and the problem; callers print it and carry on or exit.
#pragma once

#include <stdexcept>
#include <string>

namespace dtracer {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace dtracer
