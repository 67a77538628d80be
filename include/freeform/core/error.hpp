#pragma once
// One exception type for bad input and misuse. Its message says what is wrong, where, and
// which option to change (docs/design.md, "Errors"). Numerical outcomes that a caller may want
// to inspect (not converged, ill-conditioned) are status values, not exceptions.
#include <stdexcept>
#include <string>

namespace freeform {

class Error : public std::runtime_error {
public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// Throws freeform::Error with `message` when `condition` is false.
inline void require(bool condition, const std::string& message) {
  if (!condition) throw Error(message);
}

}  // namespace freeform
