#pragma once
// The corner rule (docs/algorithm.md, "Corners"): which controllers may follow a hit of boundary
// state s. E(s), narrowed where the state is within corner_eps of other faces to the controllers
// that point inward at all of them (our rule against Zeno traps: a segment then lasts at least
// corner_eps / |d . f|, so time cannot stall), with counted fallbacks when none does. The
// learner asks it at every decision; it keeps its scratch between calls.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "hybridlearn/core/batch.hpp"

namespace hybridlearn {

// Calls f(a) for every controller a whose bit is set in the `words` words at bits[w * stride].
template <class F>
void for_each_bit(const std::uint64_t* bits, std::size_t stride, int words, F&& f) {
  for (int w = 0; w < words; ++w) {
    std::uint64_t m = bits[static_cast<std::size_t>(w) * stride];
    while (m) {
      f(w * 64 + __builtin_ctzll(m));
      m &= m - 1;
    }
  }
}

class CornerRule {
 public:
  // The controllers allowed after lane `lane` hit into boundary state s, from its state b.x.
  void allow(LearnerBatch& b, int lane, int s);
  // Their bitset (shape().words() words), valid until the next allow().
  const std::uint64_t* allowed() const noexcept { return allowed_bits_.data(); }
  // True when that is all of E(s) (no corner): the lane's cached greedy choice stands.
  bool all_of_e() const noexcept { return allowed_full_; }

 private:
  bool corner_by_bitsets(LearnerBatch& b, int lane, int s);
  void keep_long_flights(LearnerBatch& b, int lane);
  double estimate_flights(LearnerBatch& b, int lane);
  double exact_flights(LearnerBatch& b, int lane);
  void corner_by_rates(LearnerBatch& b, int lane, int s);
  void candidate_rates(LearnerBatch& b, int lane, const std::vector<int>& cand);
  std::vector<int> near_faces_;
  std::vector<std::uint64_t> allowed_bits_;
  bool allowed_full_ = true;
  std::vector<double> rooms_, flights_;
  std::vector<float> room_f_, estimate_;
  std::vector<double> guards_, gather_x_, gather_u_, gather_p_, gather_dx_;
};

}  // namespace hybridlearn
