#pragma once
// Typed errors. Every message names the culprit (a flag, a key, a boundary, a controller, a lane)
// and says why, so a user can fix the input without reading the code.
#include <stdexcept>
#include <string>
#include <vector>
#include <string_view>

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

// A ValidationError about one learner of a batch. culprit() reads "learner <index + 1>: <key>"
// for messages; index() (0-based) and key() stay structured, so a caller that knows where the
// batch sits in a larger run renumbers it without parsing text.
class LearnerError : public ValidationError {
 public:
  LearnerError(int index, std::string key, std::string reason)
      : ValidationError("learner " + std::to_string(index + 1) + (key.empty() ? "" : ": " + key), std::move(reason)),
        index_(index),
        key_(std::move(key)) {}
  int index() const noexcept { return index_; }
  const std::string& key() const noexcept { return key_; }

 private:
  int index_;
  std::string key_;
};

// A number in a message, to `digits` significant digits (17: the double exactly, e.g. a time at
// which a lane failed).
std::string number_text(double v, int digits = 6);

// The one of `names` closest to a misspelt `word` (edit distance, a swap of neighbours counting
// one), when it is close enough to be a typo: at most 1 edit for words of up to 4 letters, else
// 2; "" when none is, or when two are equally close.
std::string nearest_name(std::string_view word, const std::vector<std::string>& names);

}  // namespace hybridlearn
