#pragma once
// A learner's policy: what a lane needs to fly as it would after learning. Its boundaries
// (normals, centre, offsets), its controllers and its Q table; the greedy map (V(s)'s argmax,
// varg) follows from Q and is kept beside it for readers; flying it is the learner's decision:
// V's argmax where every controller of E(s) may leave the faces the state is near, else the best
// of those that may (the corner rule, learner.corner_eps), so a flight may apply another controller.
// Written to a file by sweep/policy_file.hpp (train --policy, [output] policies), flown by
// simulate --policy. All matrices row-major.
#include <string>
#include <vector>

#include "hybridlearn/core/batch.hpp"

namespace hybridlearn {

struct Policy {
  int eta = 0, k = 0, n_internal = 0, n_input = 0;
  std::vector<double> centre;       // (n_I) the point offsets are measured from
  std::vector<double> normals;      // (eta x n_I) d_i(j)
  std::vector<double> offsets;      // (eta) h_i: boundary i is d_i . (x_I - centre) = h_i
  std::vector<double> controllers;  // (k x m) u_a(j)
  std::vector<double> q;            // ((eta+1) x k) Q(s, a); s = 0 the start, s = i boundary i
  std::vector<int> greedy;          // (eta+1) argmax over E(s) of Q(s, .), 0-based
};

// The policy lane `lane` of `b` holds now.
Policy policy_of(const LearnerBatch& b, int lane);

// Puts `p` into lane `lane` of a batch built for the same shape (usually from the same problem)
// and rebuilds its caches. Throws ValidationError(culprit, ...) when a size does not fit the
// batch, a value is not finite, or `greedy` is not the argmax its own table gives here.
void load_policy(LearnerBatch& b, int lane, const Policy& p, const std::string& culprit);

}  // namespace hybridlearn
