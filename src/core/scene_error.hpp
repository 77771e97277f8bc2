// The error a malformed scene raises; the CLI prints it and exits with status 2.
#pragma once

#include <stdexcept>

namespace shoal::core {

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace shoal::core
