// Error types shared by every stage. The CLI maps InputError to exit code 2,
// NotImplementedError to exit 3; the Python module maps them to exceptions.
#pragma once
#include <sstream>
#include <stdexcept>
#include <string>

namespace quadmatch {

/// Bad input: the mesh, an option or a file is not usable. The message says what, where, and what to do.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A number as a message shows it: 6 significant digits (1e+308, not std::to_string's 309 digits).
inline std::string numberText(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

/// A pipeline stage that does not exist yet was requested.
class NotImplementedError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

/// The user's cancel token was set while a stage was running.
class CancelledError : public std::runtime_error {
 public:
  CancelledError() : std::runtime_error("cancelled by the user") {}
};

/// A numerical or solver failure that is not the input's fault.
class SolverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace quadmatch
