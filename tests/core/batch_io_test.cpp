#include "hybridlearn/core/batch_io.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <sstream>

#include "hybridlearn/core/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

struct Interrupt {};

// Forwards to the learner and interrupts the run (as a dropped link would) after `after` calls.
class InterruptingHandler final : public HitHandler {
 public:
  InterruptingHandler(Learner& l, int after) : l_(l), after_(after) {}
  void on_hits(LearnerBatch& b, std::span<const int> lanes) override {
    l_.on_hits(b, lanes);
    if (++calls_ == after_) throw Interrupt{};
  }

 private:
  Learner& l_;
  int after_, calls_ = 0;
};

template <class T>
bool same_bits(const AlignedVector<T>& a, const AlignedVector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

LearnerParams short_params() {
  LearnerParams p;
  p.max_hits = 3000;
  p.post_convergence_hits = 500;
  p.eval_hits = 300;
  return p;
}

TEST(BatchIo, SaveLoadContinueIsBitIdenticalToAnUninterruptedRun) {
  AnalyticIntegrator integ;
  LearnerBatch whole = testing::brockett_batch(3, 4, 32, short_params());
  train(whole, integ);

  for (int cut : {1, 137, 900}) {  // at the start, mid-learning, later
    LearnerBatch first = testing::brockett_batch(3, 4, 32, short_params());
    Learner l1;
    l1.start(first);
    InterruptingHandler h(l1, cut);
    EXPECT_THROW(integ.run(first, h), Interrupt);
    std::stringstream file;
    save_batch_state(first, file);

    LearnerBatch resumed = testing::brockett_batch(3, 4, 32, short_params());
    load_batch_state(resumed, file, "state");
    Learner l2;  // no start(): the saved lanes already have their controllers
    integ.run(resumed, l2);
    for (int l = 0; l < 3; ++l) {
      const LaneResult &a = whole.results[static_cast<std::size_t>(l)], &b = resumed.results[static_cast<std::size_t>(l)];
      EXPECT_FALSE(b.failed) << b.failure;
      EXPECT_EQ(a.iterations, b.iterations) << "cut " << cut;
      EXPECT_EQ(a.learning_hits, b.learning_hits);
      EXPECT_EQ(std::memcmp(&a.greedy_rate, &b.greedy_rate, sizeof(double)), 0) << a.greedy_rate << " vs " << b.greedy_rate;
      EXPECT_EQ(std::memcmp(&a.sim_time, &b.sim_time, sizeof(double)), 0);
    }
    EXPECT_TRUE(same_bits(whole.q, resumed.q));
    EXPECT_TRUE(same_bits(whole.offsets, resumed.offsets));
    EXPECT_TRUE(same_bits(whole.x, resumed.x));
    EXPECT_TRUE(same_bits(whole.rng, resumed.rng));
    EXPECT_TRUE(same_bits(whole.pair_var, resumed.pair_var));  // the rebuilt caches agree too
    EXPECT_TRUE(same_bits(whole.vmax, resumed.vmax));
    EXPECT_TRUE(same_bits(whole.varg, resumed.varg));
  }
}

TEST(BatchIo, RefusesAnotherProblemShapeOrVersion) {
  LearnerBatch a = testing::brockett_batch(1, 4, 32, short_params(), 11);
  std::stringstream file;
  save_batch_state(a, file);
  const std::string bytes = file.str();
  auto load_into = [](LearnerBatch& b, const std::string& s) {
    std::stringstream in(s);
    try {
      load_batch_state(b, in, "--resume x");
    } catch (const ValidationError& e) {
      EXPECT_EQ(e.culprit(), "--resume x");
      return e.reason();
    }
    return std::string("loaded");
  };
  LearnerBatch other_seed = testing::brockett_batch(1, 4, 32, short_params(), 12);
  EXPECT_NE(load_into(other_seed, bytes).find("different problem (its controllers differ"), std::string::npos);
  LearnerBatch other_k = testing::brockett_batch(1, 4, 16, short_params(), 11);
  EXPECT_NE(load_into(other_k, bytes).find("k = 32, this run has 16"), std::string::npos);
  LearnerBatch same = testing::brockett_batch(1, 4, 32, short_params(), 11);
  EXPECT_NE(load_into(same, bytes.substr(0, bytes.size() / 2)).find("truncated"), std::string::npos);
  std::string v2 = bytes;
  v2[8] = 2;  // the version word follows the 8-byte magic
  EXPECT_NE(load_into(same, v2).find("has version 2"), std::string::npos);
  EXPECT_NE(load_into(same, "garbage garbage").find("not a hybridlearn learner state"), std::string::npos);
  EXPECT_EQ(load_into(same, bytes), "loaded");
}

}  // namespace
}  // namespace hybridlearn
