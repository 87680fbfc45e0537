#pragma once
// Shared test fixtures: reference problems with known answers.
#include <memory>
#include <string>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/base/error.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/systems/brockett.hpp"
#include "hybridlearn/systems/serpent.hpp"

namespace hybridlearn::testing {

inline std::shared_ptr<const BrockettSystem> brockett() {
  static auto sys = std::make_shared<const BrockettSystem>();
  return sys;
}

inline LearnerBatch brockett_batch(int lanes, int eta, int k, LearnerParams p = {}, std::uint64_t base_seed = 11) {
  BrockettSetup setup;
  setup.boundaries = eta;
  setup.controllers = k;
  std::vector<LearningProblem> probs;
  std::vector<LearnerParams> params;
  std::vector<std::uint64_t> seeds;
  for (int i = 0; i < lanes; ++i) {
    seeds.push_back(derive_seed(base_seed, static_cast<std::uint64_t>(i)));
    probs.push_back(make_brockett_problem(setup, seeds.back(), brockett()));
    params.push_back(p);
  }
  return LearnerBatch(probs, params, seeds);
}

// `lanes` 3-link serpents with 12 controllers, learner i from derive_seed(base_seed, i), every lane
// with the parameters `p` as given.
inline LearnerBatch serpent3_batch(int lanes, const LearnerParams& p, std::uint64_t base_seed) {
  static const auto sys = std::make_shared<const SerpentSystem>(3);
  SerpentSetup setup;
  setup.links = 3;
  setup.controllers = 12;
  std::vector<LearningProblem> probs;
  std::vector<std::uint64_t> seeds;
  for (int i = 0; i < lanes; ++i) {
    seeds.push_back(derive_seed(base_seed, static_cast<std::uint64_t>(i)));
    probs.push_back(make_serpent_problem(setup, seeds.back(), sys));
  }
  return LearnerBatch(probs, std::vector<LearnerParams>(static_cast<std::size_t>(lanes), p), seeds);
}

// The serpent's own learner defaults (reward, corner rule) under the test's budget p.max_hits.
inline LearnerParams serpent_params(const LearnerParams& p) {
  LearnerParams q = serpent_learner_params(p);
  q.max_hits = p.max_hits;
  return q;
}

// The square [-1, 1]^2 with 4 axis-aligned boundaries at offset h and 4 controllers
// (+x, +y, -x, -y): every entry known by hand.
inline LearningProblem square_problem(double h = 0.5) {
  LearningProblem p;
  p.system = brockett();
  p.boundaries = BoundarySet::regular_polygon(4, Eigen::Vector2d::Zero(), 0.05, 1.0);
  p.boundaries.offsets.setConstant(h);
  p.controllers.inputs.resize(4, 2);
  p.controllers.inputs << 1, 0, 0, 1, -1, 0, 0, -1;
  p.initial_state = Eigen::Vector3d::Zero();
  return p;
}

// The culprit a ValidationError thrown by f() names, or a marker when f() throws none.
template <class F>
std::string culprit_of(F&& f) {
  try {
    f();
  } catch (const ValidationError& e) {
    return e.culprit();
  }
  return "(no ValidationError)";
}

}  // namespace hybridlearn::testing
