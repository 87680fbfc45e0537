#pragma once
// One learner's world: a (shared, constant) hybrid system, its boundary set, its controller set
// and where it starts. Built once per learner by a system's set-up function (e.g.
// make_brockett_problem) from a seed, validated once, then copied into a LearnerBatch lane.
#include <memory>

#include <Eigen/Dense>

#include "hybridlearn/core/boundary_set.hpp"
#include "hybridlearn/core/controller_set.hpp"
#include "hybridlearn/core/hybrid_system.hpp"

namespace hybridlearn {

struct LearningProblem {
  std::shared_ptr<const HybridSystem> system;
  BoundarySet boundaries;
  ControllerSet controllers;
  Eigen::VectorXd initial_state;  // (n_state) x(0) = [x_I, x_E]; the reward accumulator starts at 0
  Eigen::VectorXd params;         // (n_params) per-learner system parameters
};

// Validates every part (dimensions, finiteness, boundaries, condition (3), x_I(0) strictly inside
// D-bar) and returns E(beta). Throws ValidationError naming the culprit.
ValidSets validate_problem(const LearningProblem& p);

}  // namespace hybridlearn
