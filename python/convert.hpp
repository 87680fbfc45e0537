#pragma once
// Python values <-> the schema's keys, results.csv rows <-> numpy, dicts -> TOML, traces -> numpy.
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

#include <toml++/toml.h>

#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/core/schema.hpp"
#include "hybridlearn/sweep/config.hpp"

namespace hybridlearn::python {

// A Python value as the KeySpec's type; TypeError naming the key otherwise.
KeyValue key_value(const KeySpec& spec, const pybind11::handle& v);
// keyword -> "section.key": the system's keys, then the learner's, then the integrator's
// (`integrator` itself is integrator.name). ValueError naming an unknown key.
Settings settings_of(const std::string& system, const pybind11::dict& keys);
// The rows of results.csv (header `columns`) as a numpy structured array, typed by the result
// list (core/result.hpp): flags and counts int64, hit counts that may be absent
// (periodic_iterations, ...) and rates float64 with NaN for an empty cell, seeds uint64, text str.
pybind11::object rows_to_array(const std::vector<std::string>& columns, const std::vector<std::string>& rows);
// Those hit-count columns: a DataFrame holds them as pandas' nullable Int64 (<NA> where empty).
std::vector<std::string> nullable_count_columns();
// A Python dict as a TOML table (tables, arrays, strings, numbers, booleans).
toml::table to_toml(const pybind11::dict& d);

// One learner's trace rows (the columns of train --trace) collected for numpy.
class TraceCollector final : public TraceSink {
 public:
  bool wants(int lane) const override { return lane == 0; }
  void row(const TraceRow& r) override;
  pybind11::object to_array() const;  // needs the GIL

 private:
  int n_internal_ = 0, n_external_ = 0;
  std::vector<long> hit_;
  std::vector<double> t_, x_, reward_, sigma2_;
  std::vector<int> xi_, beta_;
  std::vector<bool> explore_, evaluating_;
};

}  // namespace hybridlearn::python
