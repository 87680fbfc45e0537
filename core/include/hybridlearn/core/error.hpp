#pragma once
// Typed errors. Every message names the culprit (a flag, a key, a boundary, a controller, a lane)
// and says why, so a user can fix the input without reading the code.
#include <stdexcept>
#include <string>

namespace hybridlearn {

// Base of all errors this library throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad input: a system, boundary set, controller set or learner parameter that cannot be used.
// what() is "<culprit>: <reason>", e.g. "boundary 3: normal has length 0.5, expected 1".
class ValidationError : public Error {
 public:
  ValidationError(std::string culprit, std::string reason)
      : Error(culprit + ": " + reason), culprit_(std::move(culprit)), reason_(std::move(reason)) {}
  const std::string& culprit() const noexcept { return culprit_; }
  const std::string& reason() const noexcept { return reason_; }

 private:
  std::string culprit_;
  std::string reason_;
};

}  // namespace hybridlearn
