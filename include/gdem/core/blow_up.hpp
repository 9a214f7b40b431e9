// The error a simulation throws when its state is no longer sound.
#pragma once

#include <stdexcept>

namespace gdem {

/// A simulation whose state is no longer sound: a non-finite value, an overlap deeper than
/// allowed, a kinetic-energy runaway, a cell that collapsed or inverted. The message says
/// what happened, where (step, disc or contact) and which setting to change.
class BlowUp : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace gdem
