#include "hybridlearn/sweep/policy_file.hpp"

#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/sweep/results.hpp"

namespace hybridlearn {
namespace {

using nlohmann::json;

json rows_of(const std::vector<double>& v, int rows, int cols) {
  json out = json::array();
  for (int r = 0; r < rows; ++r)
    out.push_back(std::vector<double>(v.begin() + r * cols, v.begin() + (r + 1) * cols));
  return out;
}

std::vector<double> flat(const json& rows, const char* what) {
  std::vector<double> out;
  if (!rows.is_array()) throw ValidationError(what, "is not a list");
  for (const json& r : rows) {
    if (!r.is_array()) throw ValidationError(what, "is not a list of lists");
    for (const json& v : r) out.push_back(v.get<double>());
  }
  return out;
}

json setting_json(const KeyValue& v) {
  return std::visit([](const auto& x) { return json(x); }, v);
}

KeyValue setting_value(const json& v, const std::string& key) {
  if (v.is_boolean()) return v.get<bool>();
  if (v.is_number_integer()) return v.get<std::int64_t>();
  if (v.is_number()) return v.get<double>();
  if (v.is_string()) return v.get<std::string>();
  throw ValidationError("settings." + key, "is not a number, boolean or string");
}

json record_json(const PolicyRecord& r) {
  const Policy& p = r.policy;
  json j;
  j["learner"] = r.learner;
  j["seed"] = r.seed;
  j["system"] = r.system;
  j["greedy_rate"] = r.greedy_rate;
  json s = json::object();
  for (const auto& [key, set] : r.settings) s[key] = setting_json(set.value);
  j["settings"] = std::move(s);
  j["eta"] = p.eta;
  j["k"] = p.k;
  j["n_internal"] = p.n_internal;
  j["n_input"] = p.n_input;
  j["centre"] = p.centre;
  j["normals"] = rows_of(p.normals, p.eta, p.n_internal);
  j["offsets"] = p.offsets;
  j["controllers"] = rows_of(p.controllers, p.k, p.n_input);
  j["q"] = rows_of(p.q, p.eta + 1, p.k);
  std::vector<int> greedy;
  for (int a : p.greedy) greedy.push_back(a + 1);
  j["greedy"] = std::move(greedy);
  return j;
}

PolicyRecord record_of(const json& j) {
  PolicyRecord r;
  r.learner = j.at("learner").get<int>();
  r.seed = j.at("seed").get<std::uint64_t>();
  r.system = j.at("system").get<std::string>();
  r.greedy_rate = j.at("greedy_rate").is_number() ? j.at("greedy_rate").get<double>() : std::nan("");
  for (const auto& [key, v] : j.at("settings").items()) r.settings[key] = Setting{setting_value(v, key), 0};
  Policy& p = r.policy;
  p.eta = j.at("eta").get<int>();
  p.k = j.at("k").get<int>();
  p.n_internal = j.at("n_internal").get<int>();
  p.n_input = j.at("n_input").get<int>();
  p.centre = j.at("centre").get<std::vector<double>>();
  p.normals = flat(j.at("normals"), "normals");
  p.offsets = j.at("offsets").get<std::vector<double>>();
  p.controllers = flat(j.at("controllers"), "controllers");
  p.q = flat(j.at("q"), "q");
  for (int a : j.at("greedy").get<std::vector<int>>()) p.greedy.push_back(a - 1);
  return r;
}

}  // namespace

std::string policies_json(const std::vector<PolicyRecord>& records) {
  json j;
  j["format"] = "hybridlearn-policy";
  j["version"] = 1;
  json list = json::array();
  for (const PolicyRecord& r : records) list.push_back(record_json(r));
  j["learners"] = std::move(list);
  return j.dump(1) + "\n";
}

void write_policies(const std::string& path, const std::vector<PolicyRecord>& records) {
  write_file_atomic(path, policies_json(records));
}

std::vector<PolicyRecord> read_policies(const std::string& path, const std::string& culprit) {
  const std::string where = culprit + " " + path;
  std::ifstream in(path);
  if (!in) throw ValidationError(where, "cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  std::vector<PolicyRecord> out;
  try {
    const json j = json::parse(text.str());
    if (!j.is_object() || j.value("format", std::string()) != "hybridlearn-policy")
      throw ValidationError(where, "is not a hybridlearn policy file (no \"format\": \"hybridlearn-policy\")");
    if (j.value("version", 0) != 1)
      throw ValidationError(where, "is policy file version " + j.value("version", json()).dump() + ", this build reads version 1");
    for (const json& r : j.at("learners")) out.push_back(record_of(r));
  } catch (const json::exception& e) {
    throw ValidationError(where, std::string("is malformed: ") + e.what());
  } catch (const ValidationError& e) {
    if (e.culprit() == where) throw;
    throw ValidationError(where, e.culprit() + ": " + e.reason());
  }
  if (out.empty()) throw ValidationError(where, "holds no learners");
  return out;
}

namespace {

// One segment of a flight: from (t0, x0) under input u until the hit at (t1, x1).
struct FlownSegment {
  double t0 = 0, t1 = 0;
  std::vector<double> x0, x1, u;
  int boundary = 0, controller = 0;
};

// Wraps the learner: records the state at every hit and the segment that starts there.
class FlightRecorder final : public HitHandler {
 public:
  FlightRecorder(Learner& learner, std::vector<FlownSegment>& segs) : learner_(learner), segs_(segs) {}
  void begin(const LearnerBatch& b) {
    FlownSegment s;
    s.t0 = b.t[0];
    s.x0 = state(b);
    s.u = input(b);
    s.boundary = b.beta[0];
    s.controller = b.xi[0] + 1;
    segs_.push_back(std::move(s));
  }
  void on_hits(LearnerBatch& b, std::span<const int> lanes) override {
    segs_.back().t1 = b.t[0];
    segs_.back().x1 = state(b);
    learner_.on_hits(b, lanes);
    if (b.active(0)) begin(b);
  }

 private:
  static std::vector<double> state(const LearnerBatch& b) {
    std::vector<double> x;
    for (int j = 0; j < b.shape().n_ode(); ++j) x.push_back(b.x[b.at(j, 0)]);
    return x;
  }
  static std::vector<double> input(const LearnerBatch& b) {
    std::vector<double> u;
    for (int j = 0; j < b.shape().n_input; ++j) u.push_back(b.u[b.at(j, 0)]);
    return u;
  }
  Learner& learner_;
  std::vector<FlownSegment>& segs_;
};

// Classical RK4 on the system's flow under a constant input, from y (at t) to t_end.
void rk4_to(const HybridSystem& sys, const std::vector<double>& u, const std::vector<double>& params, double fps,
            std::vector<double>& y, double& t, double t_end) {
  const int n = static_cast<int>(y.size());
  const int steps = std::max(1, static_cast<int>(std::ceil((t_end - t) * fps * 8.0)));
  const double h = (t_end - t) / steps;
  std::vector<double> k1(n), k2(n), k3(n), k4(n), tmp(n);
  const double* p = params.empty() ? nullptr : params.data();
  for (int s = 0; s < steps; ++s) {
    sys.flow(1, 1, y.data(), u.data(), p, k1.data());
    for (int i = 0; i < n; ++i) tmp[i] = y[i] + 0.5 * h * k1[i];
    sys.flow(1, 1, tmp.data(), u.data(), p, k2.data());
    for (int i = 0; i < n; ++i) tmp[i] = y[i] + 0.5 * h * k2[i];
    sys.flow(1, 1, tmp.data(), u.data(), p, k3.data());
    for (int i = 0; i < n; ++i) tmp[i] = y[i] + h * k3[i];
    sys.flow(1, 1, tmp.data(), u.data(), p, k4.data());
    for (int i = 0; i < n; ++i) y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
  t = t_end;
}

void sample_frames(const HybridSystem& sys, const std::vector<double>& params, const std::vector<FlownSegment>& segs,
                   int index, double fps, bool last, PolicyFlight& out) {
  const FlownSegment& s = segs[static_cast<std::size_t>(index)];
  std::vector<double> y = s.x0;
  double t = s.t0;
  for (long f = static_cast<long>(std::ceil(s.t0 * fps));; ++f) {
    const double tf = static_cast<double>(f) / fps;
    if (tf > s.t1 || (tf == s.t1 && !last)) break;
    if (tf > t) rk4_to(sys, s.u, params, fps, y, t, tf);
    out.t.push_back(tf);
    out.segment.push_back(index + 1);
    out.boundary.push_back(s.boundary);
    out.controller.push_back(s.controller);
    out.x.insert(out.x.end(), y.begin(), y.end());
  }
}

}  // namespace

PolicyFlight fly_policy(const PolicyRecord& rec, const FlightOptions& o) {
  if (o.hits < 1) throw ValidationError("hits", "must be >= 1, got " + std::to_string(o.hits));
  if (!(o.fps > 0.0) || !std::isfinite(o.fps)) throw ValidationError("fps", "must be a finite number > 0");
  // The resolved keys rebuild the learner's point; a tolerance of 0 is how they record an
  // integrator without one (analytic), which no key may say.
  Settings given = rec.settings;
  for (const char* tol : {"integrator.rtol", "integrator.atol"})
    if (auto it = given.find(tol); it != given.end() && it->second.value == KeyValue{0.0}) given.erase(it);
  SystemCache cache;
  const SweepPoint pt = resolve_point(given, rec.seed, cache);
  LearnerParams lp = pt.params;
  lp.lanes = 1;
  lp.eval_burn_in_hits = 0;
  lp.eval_hits = o.hits;
  lp.evaluate_every = 0;
  LearnerBatch b({pt.make_problem(rec.seed)}, {lp}, {rec.seed});
  load_policy(b, 0, rec.policy, "policy");
  const HybridSystem& sys = b.system();
  PolicyFlight out;
  for (int j = 0; j < sys.n_internal(); ++j) out.columns.push_back("x_I" + std::to_string(j + 1));
  for (int j = 0; j < sys.n_external(); ++j) out.columns.push_back("x_E" + std::to_string(j + 1));
  out.columns.push_back("r");
  std::vector<double> params;
  for (int j = 0; j < sys.n_params(); ++j) params.push_back(b.sys_params[b.at(j, 0)]);
  Learner learner;
  learner.begin_frozen_evaluation(b, 0);
  std::vector<FlownSegment> segs;
  FlightRecorder recorder(learner, segs);
  recorder.begin(b);
  make_integrator_factory(pt.integrator)()->run(b, recorder);
  if (b.phase[0] == LanePhase::failed) out.failure = b.results[0].failure;
  if (segs.back().x1.empty()) segs.pop_back();  // the segment a failure cut short
  for (std::size_t i = 0; i < segs.size(); ++i)
    sample_frames(sys, params, segs, static_cast<int>(i), o.fps, i + 1 == segs.size(), out);
  for (std::size_t i = 0; i <= segs.size() && !segs.empty(); ++i) {
    const bool end = i == segs.size();
    out.hit_t.push_back(end ? segs.back().t1 : segs[i].t0);
    const std::vector<double>& x = end ? segs.back().x1 : segs[i].x0;
    out.hit_x.insert(out.hit_x.end(), x.begin(), x.end());
    out.hit_controller.push_back(end ? 0 : segs[i].controller);
  }
  out.hits = static_cast<long>(segs.size());
  if (!segs.empty()) {
    const int rr = sys.reward_row();
    out.end_t = segs.back().t1;
    out.rate = (segs.back().x1[static_cast<std::size_t>(rr)] - segs.front().x0[static_cast<std::size_t>(rr)]) /
               (out.end_t - segs.front().t0);
  }
  return out;
}

}  // namespace hybridlearn
