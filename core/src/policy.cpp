#include "hybridlearn/core/policy.hpp"

#include <cmath>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {

Policy policy_of(const LearnerBatch& b, int lane) {
  const BatchShape& s = b.shape();
  Policy p;
  p.eta = s.eta;
  p.k = s.k;
  p.n_internal = s.n_internal;
  p.n_input = s.n_input;
  for (int j = 0; j < s.n_internal; ++j) p.centre.push_back(b.centre[b.at(j, lane)]);
  for (int i = 0; i < s.eta * s.n_internal; ++i) p.normals.push_back(b.normals[b.at(i, lane)]);
  for (int i = 0; i < s.eta; ++i) p.offsets.push_back(b.offsets[b.at(i, lane)]);
  for (int a = 0; a < s.k; ++a)
    for (int j = 0; j < s.n_input; ++j) p.controllers.push_back(b.controllers[b.ctrl_at(a, j, lane)]);
  for (int pair = 0; pair < s.pairs(); ++pair) p.q.push_back(b.q[b.pair_at(pair, lane)]);
  for (int st = 0; st < s.states(); ++st) p.greedy.push_back(b.varg[b.at(st, lane)]);
  return p;
}

namespace {
void check_size(const std::vector<double>& v, int want, const std::string& culprit, const char* what) {
  if (static_cast<int>(v.size()) != want)
    throw ValidationError(culprit, std::string(what) + " has " + std::to_string(v.size()) + " values, this problem needs " +
                                       std::to_string(want));
  for (double x : v)
    if (!std::isfinite(x)) throw ValidationError(culprit, std::string(what) + " holds a value that is not finite");
}
}  // namespace

void load_policy(LearnerBatch& b, int lane, const Policy& p, const std::string& culprit) {
  const BatchShape& s = b.shape();
  if (p.eta != s.eta || p.k != s.k || p.n_internal != s.n_internal || p.n_input != s.n_input)
    throw ValidationError(culprit, "is for eta=" + std::to_string(p.eta) + " k=" + std::to_string(p.k) +
                                       ", its settings build eta=" + std::to_string(s.eta) + " k=" + std::to_string(s.k));
  check_size(p.centre, s.n_internal, culprit, "centre");
  check_size(p.normals, s.eta * s.n_internal, culprit, "normals");
  check_size(p.offsets, s.eta, culprit, "offsets");
  check_size(p.controllers, s.k * s.n_input, culprit, "controllers");
  check_size(p.q, s.pairs(), culprit, "q");
  for (int j = 0; j < s.n_internal; ++j) b.centre[b.at(j, lane)] = p.centre[static_cast<std::size_t>(j)];
  for (int i = 0; i < s.eta * s.n_internal; ++i) b.normals[b.at(i, lane)] = p.normals[static_cast<std::size_t>(i)];
  for (int i = 0; i < s.eta; ++i) b.offsets[b.at(i, lane)] = p.offsets[static_cast<std::size_t>(i)];
  for (int a = 0; a < s.k; ++a)
    for (int j = 0; j < s.n_input; ++j)
      b.controllers[b.ctrl_at(a, j, lane)] = p.controllers[static_cast<std::size_t>(a * s.n_input + j)];
  for (int pair = 0; pair < s.pairs(); ++pair) b.q[b.pair_at(pair, lane)] = p.q[static_cast<std::size_t>(pair)];
  if (!b.rebuild_caches(lane)) throw ValidationError(culprit, "leaves a boundary with no valid controller");
  if (static_cast<int>(p.greedy.size()) != s.states())
    throw ValidationError(culprit, "greedy has " + std::to_string(p.greedy.size()) + " entries, needs eta + 1 = " +
                                       std::to_string(s.states()));
  for (int st = 0; st < s.states(); ++st)
    if (b.varg[b.at(st, lane)] != p.greedy[static_cast<std::size_t>(st)])
      throw ValidationError(culprit, "greedy entry " + std::to_string(st) + " is controller " +
                                         std::to_string(p.greedy[static_cast<std::size_t>(st)] + 1) + ", its q table's argmax is " +
                                         std::to_string(b.varg[b.at(st, lane)] + 1));
}

}  // namespace hybridlearn
