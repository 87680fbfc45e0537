#include "convert.hpp"

#include <pybind11/numpy.h>

#include <algorithm>
#include <cstdint>
#include <limits>

#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/result.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/sweep/results.hpp"
#include "hybridlearn/systems/registry.hpp"

namespace py = pybind11;

namespace hybridlearn::python {

namespace hl = hybridlearn;

namespace {
const hl::KeySpec* find(const std::vector<hl::KeySpec>& specs, const std::string& name) {
  for (const auto& s : specs)
    if (s.name == name) return &s;
  return nullptr;
}
toml::table to_toml_table(const py::dict& d);
void put(toml::table& t, const std::string& k, const py::handle& v);
}  // namespace

hl::KeyValue key_value(const hl::KeySpec& spec, const py::handle& v) {
  const std::string& k = spec.name;
  switch (spec.type) {
    case hl::KeyType::integer:
      if (py::isinstance<py::bool_>(v) || !py::isinstance<py::int_>(v))
        throw py::type_error(k + ": expected an integer, got " + std::string(py::str(v.get_type().attr("__name__"))));
      return static_cast<std::int64_t>(v.cast<long long>());
    case hl::KeyType::real:
      if (py::isinstance<py::bool_>(v) || !(py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)))
        throw py::type_error(k + ": expected a number, got " + std::string(py::str(v.get_type().attr("__name__"))));
      return v.cast<double>();
    case hl::KeyType::boolean:
      if (!py::isinstance<py::bool_>(v))
        throw py::type_error(k + ": expected True or False, got " + std::string(py::str(v.get_type().attr("__name__"))));
      return v.cast<bool>();
    case hl::KeyType::choice:
      if (!py::isinstance<py::str>(v))
        throw py::type_error(k + ": expected a string, got " + std::string(py::str(v.get_type().attr("__name__"))));
      return v.cast<std::string>();
  }
  throw py::type_error(k + ": unknown key type");
}

hl::Settings settings_of(const std::string& system, const py::dict& keys) {
  const hl::SystemDescriptor& d = [&]() -> const hl::SystemDescriptor& {
    try {
      return hl::find_system(system);
    } catch (const hl::ValidationError& e) {
      throw py::value_error("system: " + e.reason());
    }
  }();
  hl::Settings s;
  s["system.name"] = hl::Setting{system, 0};
  for (const auto& [kh, v] : keys) {
    const std::string key = py::str(kh);
    if (const hl::KeySpec* k = find(d.keys, key)) s["system." + key] = hl::Setting{key_value(*k, v), 0};
    else if (const hl::KeySpec* l = find(hl::learner_key_specs(), key)) s["learner." + key] = hl::Setting{key_value(*l, v), 0};
    else if (key == "integrator") s["integrator.name"] = hl::Setting{key_value(*find(hl::integrator_keys(), "name"), v), 0};
    else if (const hl::KeySpec* i = find(hl::integrator_keys(), key)) s["integrator." + key] = hl::Setting{key_value(*i, v), 0};
    else if (const std::string why = hl::renamed_key_reason("learner." + key); !why.empty())
      throw py::value_error(key + ": " + why);
    else
      throw py::value_error(key + ": not a key of system '" + system + "', the learner or the integrator (expected one of " +
                            hl::key_names(d.keys) + "; " + hl::key_names(hl::learner_key_specs()) + "; integrator, rtol, atol)");
  }
  return s;
}

namespace {
// A column's numpy type: from its kind in the result list (core/result.hpp), the identity
// columns as integers, the grid's coordinates as text. Empty cells are NaN, never a number.
const char* dtype_of(const std::string& column) {
  if (column == "learner" || column == "point" || column == "trial") return "i8";
  for (const hl::ResultField& f : hl::result_fields()) {
    if (column != f.name) continue;
    switch (f.kind) {
      case hl::ResultKind::seed: return "u8";
      case hl::ResultKind::flag:
      case hl::ResultKind::count: return "i8";
      case hl::ResultKind::hits:
      case hl::ResultKind::real:
      case hl::ResultKind::rate:
      case hl::ResultKind::maybe: return "f8";
      default: return "O";
    }
  }
  return "O";
}
}  // namespace

std::vector<std::string> nullable_count_columns() {
  std::vector<std::string> out;
  for (const hl::ResultField& f : hl::result_fields())
    if (f.kind == hl::ResultKind::hits && f.column != hl::ResultColumn::never) out.push_back(f.name);
  return out;
}

py::object rows_to_array(const std::vector<std::string>& columns, const std::vector<std::string>& rows) {
  py::module_ np = py::module_::import("numpy");
  py::list dtype, records;
  std::vector<std::string> types;
  for (const auto& c : columns) {
    types.emplace_back(dtype_of(c));
    dtype.append(py::make_tuple(c, types.back()));
  }
  for (const auto& row : rows) {
    std::string line = row;
    if (!line.empty() && line.back() == '\n') line.pop_back();
    const std::vector<std::string> f = hl::split_csv_line(line);
    py::list rec;
    for (std::size_t j = 0; j < columns.size(); ++j) {
      if (types[j] == "u8") rec.append(py::int_(std::stoull(f[j])));
      else if (types[j] == "i8") rec.append(std::stoll(f[j]));
      else if (types[j] == "f8") rec.append(f[j].empty() ? std::numeric_limits<double>::quiet_NaN() : std::stod(f[j]));
      else rec.append(py::str(f[j]));
    }
    records.append(py::tuple(rec));
  }
  return np.attr("array")(records, py::arg("dtype") = np.attr("dtype")(dtype));
}

namespace {
toml::array to_toml_array(const py::handle& v) {
  toml::array a;
  for (const auto& e : v) {
    if (py::isinstance<py::dict>(e)) a.push_back(to_toml_table(e.cast<py::dict>()));
    else if (py::isinstance<py::bool_>(e)) a.push_back(e.cast<bool>());
    else if (py::isinstance<py::int_>(e)) a.push_back(e.cast<std::int64_t>());
    else if (py::isinstance<py::float_>(e)) a.push_back(e.cast<double>());
    else if (py::isinstance<py::str>(e)) a.push_back(e.cast<std::string>());
    else throw py::type_error("sweep: an array element of type " + std::string(py::str(e.get_type().attr("__name__"))));
  }
  return a;
}
void put(toml::table& t, const std::string& k, const py::handle& v) {
  if (py::isinstance<py::dict>(v)) t.insert(k, to_toml_table(v.cast<py::dict>()));
  else if (py::isinstance<py::bool_>(v)) t.insert(k, v.cast<bool>());
  else if (py::isinstance<py::int_>(v)) t.insert(k, v.cast<std::int64_t>());
  else if (py::isinstance<py::float_>(v)) t.insert(k, v.cast<double>());
  else if (py::isinstance<py::str>(v)) t.insert(k, v.cast<std::string>());
  else if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) t.insert(k, to_toml_array(v));
  else throw py::type_error(k + ": a value of type " + std::string(py::str(v.get_type().attr("__name__"))));
}
}  // namespace

toml::table to_toml(const py::dict& d) { return to_toml_table(d); }

namespace {
toml::table to_toml_table(const py::dict& d) {
  toml::table t;
  for (const auto& [k, v] : d) put(t, py::str(k), v);
  return t;
}
}  // namespace

void TraceCollector::row(const TraceRow& r) {
  n_internal_ = r.n_internal;
  n_external_ = r.n_external;
  hit_.push_back(r.hit);
  t_.push_back(r.t);
  x_.insert(x_.end(), r.x, r.x + r.n_internal + r.n_external);
  reward_.push_back(r.reward);
  xi_.push_back(r.xi);
  beta_.push_back(r.beta);
  sigma2_.push_back(r.sigma2);
  explore_.push_back(r.explore);
  evaluating_.push_back(r.evaluating);
}

// The columns of train --trace (sweep/src/trace_csv.cpp), phase as 'learn' or 'eval'.
py::object TraceCollector::to_array() const {
  py::module_ np = py::module_::import("numpy");
  py::list dtype;
  dtype.append(py::make_tuple("hit", "i8"));
  dtype.append(py::make_tuple("t", "f8"));
  for (int j = 0; j < n_internal_; ++j) dtype.append(py::make_tuple("x_I" + std::to_string(j + 1), "f8"));
  for (int j = 0; j < n_external_; ++j) dtype.append(py::make_tuple("x_E" + std::to_string(j + 1), "f8"));
  dtype.append(py::make_tuple("reward", "f8"));
  dtype.append(py::make_tuple("xi", "i8"));
  dtype.append(py::make_tuple("beta", "i8"));
  dtype.append(py::make_tuple("sigma2", "f8"));
  dtype.append(py::make_tuple("explore", "?"));
  dtype.append(py::make_tuple("phase", "U5"));
  const std::size_t n = hit_.size(), w = static_cast<std::size_t>(n_internal_ + n_external_);
  py::list records;
  for (std::size_t i = 0; i < n; ++i) {
    py::list rec;
    rec.append(hit_[i]);
    rec.append(t_[i]);
    for (std::size_t j = 0; j < w; ++j) rec.append(x_[i * w + j]);
    rec.append(reward_[i]);
    rec.append(xi_[i]);
    rec.append(beta_[i]);
    rec.append(sigma2_[i]);
    rec.append(static_cast<bool>(explore_[i]));
    rec.append(evaluating_[i] ? "eval" : "learn");
    records.append(py::tuple(rec));
  }
  return np.attr("array")(records, py::arg("dtype") = np.attr("dtype")(dtype));
}

}  // namespace hybridlearn::python
