#include "hybridlearn/core/batch_io.hpp"

#include <gtest/gtest.h>

#include <functional>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <type_traits>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

struct Interrupt {};

// Forwards to the learner and interrupts the run (as a dropped link would) after `after` calls,
// or at the first call after which `when` holds.
class InterruptingHandler final : public HitHandler {
 public:
  InterruptingHandler(Learner& l, int after) : l_(l), after_(after) {}
  InterruptingHandler(Learner& l, std::function<bool(const LearnerBatch&)> when) : l_(l), when_(std::move(when)) {}
  void on_hits(LearnerBatch& b, std::span<const int> lanes) override {
    l_.on_hits(b, lanes);
    if (++calls_ == after_ || (when_ && when_(b))) throw Interrupt{};
  }

 private:
  Learner& l_;
  int after_ = -1, calls_ = 0;
  std::function<bool(const LearnerBatch&)> when_;
};

// Every buffer's bytes, by name; `with_caches` false: only the saved ones.
std::map<std::string, std::string> buffer_bytes(const LearnerBatch& b, bool with_caches = false) {
  std::map<std::string, std::string> out;
  b.for_each_buffer([&](const char* name, const auto& v, BufferRole role) {
    if (with_caches || role != BufferRole::cache)
      out[name].assign(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0]));
  });
  return out;
}

// Changes every element of a buffer (a phase to the next phase).
template <class T>
void perturb(AlignedVector<T>& v) {
  for (T& e : v) {
    if constexpr (std::is_enum_v<T>) e = static_cast<T>((static_cast<int>(e) + 1) % 5);
    else if constexpr (std::is_floating_point_v<T>) e = std::isfinite(e) ? e + 0.375 : 0.375;  // -inf + x = -inf
    else e = static_cast<T>(e + 1);
  }
}

// A result field's bytes (a string's characters, a vector's elements), for bit-exact comparison.
template <class T>
std::string field_bytes(const T& v) {
  if constexpr (std::is_same_v<T, std::string>) return v;
  else if constexpr (std::is_same_v<T, std::vector<double>>)
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
  else return std::string(reinterpret_cast<const char*>(&v), sizeof v);
}

// name -> bytes of every field of the result list that a save file keeps (core/result.hpp).
std::map<std::string, std::string> saved_fields(const LaneResult& r) {
  std::map<std::string, std::string> out;
  r.for_each_field([&](const char* name, const auto& v, ResultKind, ResultColumn, int save) {
    if (save >= 0) out[name] = field_bytes(v);
  });
  return out;
}

// Every field a save file keeps, doubles bit for bit.
void expect_same_results(const LaneResult& a, const LaneResult& b, const std::string& what) {
  const auto fa = saved_fields(a), fb = saved_fields(b);
  for (const auto& [name, bytes] : fa) EXPECT_EQ(bytes, fb.at(name)) << what << ": result field " << name;
}

// Gives every field of a result a value unlike its default and unlike the other fields'.
void perturb_result(LaneResult& r) {
  int n = 0;
  r.for_each_field([&](const char*, auto& v, ResultKind, ResultColumn, int) {
    using T = std::decay_t<decltype(v)>;
    ++n;
    if constexpr (std::is_same_v<T, bool>) v = !v;
    else if constexpr (std::is_same_v<T, LearnerStatus>) v = LearnerStatus::failed;
    else if constexpr (std::is_same_v<T, std::string>) v = "lost " + std::to_string(n);
    else if constexpr (std::is_same_v<T, std::vector<double>>) v = {0.25 * n, 0.5};
    else if constexpr (std::is_same_v<T, double>) v = 0.8125 + n;
    else v = static_cast<T>(100 * n + 7);
  });
}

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
      EXPECT_FALSE(b.failed()) << b.failure;
      EXPECT_EQ(a.periodic_iterations, b.periodic_iterations) << "cut " << cut;
      EXPECT_EQ(a.learning_hits, b.learning_hits);
      EXPECT_EQ(std::memcmp(&a.greedy_rate, &b.greedy_rate, sizeof(double)), 0) << a.greedy_rate << " vs " << b.greedy_rate;
      EXPECT_EQ(std::memcmp(&a.sim_time, &b.sim_time, sizeof(double)), 0);
    }
    EXPECT_TRUE(same_bits(whole.q, resumed.q));
    EXPECT_TRUE(same_bits(whole.offsets, resumed.offsets));
    EXPECT_TRUE(same_bits(whole.x, resumed.x));
    EXPECT_TRUE(same_bits(whole.rng, resumed.rng));
    EXPECT_TRUE(same_bits(whole.vmax, resumed.vmax));  // the rebuilt caches agree too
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
  EXPECT_NE(load_into(other_seed, bytes).find("different problem (its problem_id differ"), std::string::npos);
  LearnerBatch other_k = testing::brockett_batch(1, 4, 16, short_params(), 11);
  EXPECT_NE(load_into(other_k, bytes).find("k = 32, this run has 16"), std::string::npos);
  LearnerBatch same = testing::brockett_batch(1, 4, 32, short_params(), 11);
  EXPECT_NE(load_into(same, bytes.substr(0, bytes.size() / 2)).find("truncated"), std::string::npos);
  std::string v1 = bytes;
  v1[8] = static_cast<char>(kBatchStateVersion - 1);  // the version word follows the 8-byte magic
  EXPECT_NE(load_into(same, v1).find("has version " + std::to_string(kBatchStateVersion - 1) + ", this build reads version " +
                                     std::to_string(kBatchStateVersion)),
            std::string::npos);
  EXPECT_NE(load_into(same, "garbage garbage").find("not a hybridlearn learner state"), std::string::npos);
  EXPECT_EQ(load_into(same, bytes), "loaded");
}

// A run saved in the middle of cycle tuning (mode adaptive: offsets, normals and controllers are
// being changed) continues bit for bit as the run that was never interrupted.
TEST(BatchIo, SaveLoadInTheMiddleOfTuningContinuesBitIdentically) {
  LearnerParams p = apply_mode({}, "adaptive");
  ASSERT_TRUE(p.tune_offsets && p.learn_orientation && p.learn_controllers);
  p.post_convergence_hits = 3000;
  p.tune_after_hits = 1000;
  p.eval_hits = 300;
  auto make = [&] { return testing::brockett_batch(4, 4, 32, p, 21); };
  AnalyticIntegrator integ;
  LearnerBatch whole = make();
  train(whole, integ);
  for (long trials : {1L, 6L}) {  // just after the first trial began, and later
    LearnerBatch first = make();
    Learner l1;
    l1.start(first);
    InterruptingHandler h(l1, [trials](const LearnerBatch& b) {
      for (int l = 0; l < b.lanes(); ++l)
        if (b.phase[static_cast<std::size_t>(l)] == LanePhase::tuning && b.tune.trials[static_cast<std::size_t>(l)] >= trials)
          return true;
      return false;
    });
    ASSERT_THROW(integ.run(first, h), Interrupt) << "no lane reached tuning";
    std::stringstream file;
    save_batch_state(first, file);
    LearnerBatch resumed = make();
    load_batch_state(resumed, file, "state");
    EXPECT_EQ(buffer_bytes(first, true), buffer_bytes(resumed, true)) << "the rebuilt caches equal the saved run's";
    Learner l2;
    integ.run(resumed, l2);
    long accepted = 0;  // kept moves after the cut
    for (int l = 0; l < 4; ++l) accepted -= first.tune.accepted[static_cast<std::size_t>(l)];
    for (int l = 0; l < 4; ++l) {
      EXPECT_FALSE(resumed.results[static_cast<std::size_t>(l)].failed()) << resumed.results[static_cast<std::size_t>(l)].failure;
      expect_same_results(whole.results[static_cast<std::size_t>(l)], resumed.results[static_cast<std::size_t>(l)],
                          "trials " + std::to_string(trials) + " lane " + std::to_string(l));
      accepted += resumed.results[static_cast<std::size_t>(l)].tune_accepted;
    }
    EXPECT_GT(accepted, 0) << "the tuning changed parameters after the resume point too";
    EXPECT_EQ(buffer_bytes(whole, true), buffer_bytes(resumed, true));  // normals, controllers, tune.* ...
  }
}

TEST(BatchIo, OlderVersionIsRefusedNamingTheFileAndTheVersions) {
  LearnerBatch a = testing::brockett_batch(1, 4, 32, short_params());
  const std::string path = ::testing::TempDir() + "batch_io_old_version.state";
  save_batch_state(a, path, "--state");
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  bytes[8] = 1;  // what the first format wrote
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  try {
    load_batch_state(a, path, "--resume");
    ADD_FAILURE() << "an old state was loaded";
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "--resume " + path);
    EXPECT_NE(e.reason().find("version 1"), std::string::npos) << e.reason();
    EXPECT_NE(e.reason().find("version " + std::to_string(kBatchStateVersion)), std::string::npos) << e.reason();
  }
  std::remove(path.c_str());
}

// Every state and stat buffer of the table, and every saved field of a result slot, is saved and
// restored: each is changed, saved, and found changed in a fresh batch after the load. A changed
// param buffer refuses the file by name.
TEST(BatchIo, EveryBufferOfTheTableRoundTrips) {
  LearnerParams every = apply_mode({}, "adaptive");
  every.keep_best = true;  // allocates best_q
  LearnerBatch changed = testing::brockett_batch(3, 4, 32, every);
  const auto fresh = buffer_bytes(changed);
  int restored = 0;
  changed.for_each_buffer([&](const char*, auto& v, BufferRole role) {
    if (role == BufferRole::state || role == BufferRole::stat) perturb(v), ++restored;
  });
  LaneResult& slot = changed.results[1];
  perturb_result(slot);
  for (const auto& [name, bytes] : saved_fields(LaneResult{}))
    EXPECT_NE(saved_fields(slot).at(name), bytes) << "result field " << name << " was not changed";
  std::stringstream file;
  save_batch_state(changed, file);
  LearnerBatch loaded = testing::brockett_batch(3, 4, 32, every);
  load_batch_state(loaded, file, "state");
  expect_same_results(changed.results[1], loaded.results[1], "result slot");
  EXPECT_EQ(loaded.results[0].seed, changed.results[0].seed);
  const auto want = buffer_bytes(changed), got = buffer_bytes(loaded);
  int checked = 0;
  loaded.for_each_buffer([&](const char* name, const auto&, BufferRole role) {
    if (role == BufferRole::cache) return;
    EXPECT_EQ(got.at(name), want.at(name)) << name << " was not restored";
    if (role != BufferRole::param) {
      EXPECT_NE(got.at(name), fresh.at(name)) << name << " was not changed";
    }
    ++checked;
  });
  EXPECT_EQ(checked, static_cast<int>(want.size()));
  EXPECT_GT(restored, 40);  // the batch's and the tuning's lists
  // A param buffer that differs: the file belongs to another problem, and nothing is loaded.
  LearnerBatch other = testing::brockett_batch(3, 4, 32, apply_mode({}, "adaptive"));
  const auto before = buffer_bytes(other, true);
  other.for_each_buffer([&](const char* name, auto& v, BufferRole role) {
    if (role != BufferRole::param) return;
    LearnerBatch mine = testing::brockett_batch(3, 4, 32, apply_mode({}, "adaptive"));
    mine.for_each_buffer([&](const char* n2, auto& v2, BufferRole) {
      if (std::string(n2) == name) perturb(v2);
    });
    std::stringstream f;
    save_batch_state(mine, f);
    try {
      load_batch_state(other, f, "state");
      ADD_FAILURE() << name << ": a changed param buffer was accepted";
    } catch (const ValidationError& e) {
      EXPECT_NE(e.reason().find(std::string("its ") + name + " differ"), std::string::npos) << e.reason();
    }
    (void)v;
  });
  EXPECT_EQ(buffer_bytes(other, true), before);
}

}  // namespace
}  // namespace hybridlearn

namespace hybridlearn {
namespace {

// The result records close a save file in the layout earlier builds wrote (kBatchStateVersion 4,
// then version 5's two rate-window fields appended): written out here by hand, field by field,
// independently of the result list's save slots.
TEST(BatchIo, ResultRecordKeepsItsHistoricLayout) {
  LearnerBatch b = testing::brockett_batch(2, 4, 32, {});
  for (LaneResult& r : b.results) perturb_result(r);
  std::string want;
  auto put = [&want](const auto& v) { want += field_bytes(v); };
  for (const LaneResult& r : b.results) {
    put(r.seed), put(std::uint8_t{r.periodic}), put(std::int64_t{r.periodic_iterations});
    put(std::int64_t{r.learning_hits}), put(std::int64_t{r.explore_hits}), put(r.greedy_rate), put(r.sim_time);
    put(std::int64_t{r.integrator_steps}), put(std::int64_t{r.rhs_evals}), put(std::int64_t{r.corner_fallbacks});
    put(std::int64_t{r.tune_trials}), put(std::int64_t{r.tune_accepted}), put(r.tune_rate), put(std::int64_t{r.tune_start});
    put(std::uint8_t{r.steady}), put(std::int64_t{r.steady_iterations});
    put(std::uint64_t{r.evaluation_rates.size()}), put(r.evaluation_rates), put(std::int64_t{r.hits_to_target});
    put(std::uint8_t{r.failed()}), put(static_cast<std::uint32_t>(r.failure.size())), put(r.failure);
    put(r.best_window_rate), put(r.low_window_after_steady);
  }
  std::stringstream file;
  save_batch_state(b, file);
  const std::string bytes = file.str();
  ASSERT_GE(bytes.size(), want.size());
  EXPECT_EQ(bytes.substr(bytes.size() - want.size()), want);
}

}  // namespace
}  // namespace hybridlearn
