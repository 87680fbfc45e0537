// Run control: pausing a batch for evaluations and snapshots, and train(), which drives a batch
// from its start (or a snapshot) to its results.
#include <algorithm>
#include <limits>
#include <map>
#include <vector>

#include "hybridlearn/core/learner.hpp"

namespace hybridlearn {

long target_run(LearnerBatch& b, int lane, double rate) {
  const auto L = static_cast<std::size_t>(lane);
  std::int64_t& since = b.target_since[L];
  if (!(rate >= b.params(lane).target_rate)) since = -1;
  else if (since < 0) since = b.hits[L];
  return since;
}

void Learner::saved() {
  pausing_ = false;
  if (control_ && control_->interval_s > 0.0)
    next_save_ = std::chrono::steady_clock::now() +
                 std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(control_->interval_s));
}

namespace {
void pause_lane(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  if (b.phase[L] == LanePhase::paused || !b.active(lane)) return;
  b.resume_phase[L] = b.phase[L];
  b.phase[L] = LanePhase::paused;
}
}  // namespace

// After a hit: an evaluation (LearnerParams::evaluate_every) leaves the lane waiting, its next
// segment chosen, until train() has evaluated a copy of it (the hit that ends learning is none:
// the final evaluation measures that policy); a due snapshot pauses every lane at its next hit.
void Learner::pause_at_hit(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  const long every = b.params(lane).evaluate_every;
  const LanePhase ph = b.phase[L];
  if (every > 0 && b.hits[L] % every == 0 && (ph == LanePhase::learning || ph == LanePhase::tuning) && !b.evaluation_due[L]) {
    b.evaluation_due[L] = 1;
    pause_lane(b, lane);
  }
  if (b.params(lane).lanes > 1 && ph == LanePhase::learning && b.hits[L] % b.params(lane).exchange_every == 0) {
    b.exchange_due[L] = 1;
    pause_lane(b, lane);
  }
  if (pausing_) pause_lane(b, lane);
}

namespace {
// The paused lanes' evaluations: one batch of copies evaluates them all (the same integrator;
// its per-lane state lives in the batch, so the originals resume exactly), and each original
// records its rate.
void run_due_evaluations(LearnerBatch& b, std::span<const int> lanes, SegmentIntegrator& integrator) {
  LearnerBatch copy = b.clone_lanes(lanes);
  Learner evaluator;
  for (int c = 0; c < copy.lanes(); ++c) evaluator.begin_frozen_evaluation(copy, c);
  integrator.run(copy, evaluator);
  for (int c = 0; c < copy.lanes(); ++c) {
    const LaneResult& r = copy.results[static_cast<std::size_t>(c)];
    const double rate = r.failed() ? std::numeric_limits<double>::quiet_NaN() : r.greedy_rate;
    const int l = lanes[static_cast<std::size_t>(c)];
    b.results[static_cast<std::size_t>(l)].evaluation_rates.push_back(rate);
    target_run(b, l, rate);
  }
}
}  // namespace

namespace {
double rate_since_exchange(const LearnerBatch& b, int l) {
  const auto L = static_cast<std::size_t>(l);
  const double r = b.x[b.at(b.system().reward_row(), l)];
  return b.t[L] > b.xchg_t0[L] ? (r - b.xchg_r0[L]) / (b.t[L] - b.xchg_t0[L]) : 0.0;
}

}  // namespace

void exchange_lanes(LearnerBatch& b, std::span<const int> lanes) {
  const int n = static_cast<int>(lanes.size());
  std::vector<double> rate;
  for (int l : lanes) rate.push_back(rate_since_exchange(b, l));
  std::vector<int> order(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
  std::stable_sort(order.begin(), order.end(), [&](int a, int c) { return rate[static_cast<std::size_t>(a)] > rate[static_cast<std::size_t>(c)]; });
  const int m = std::min(n / 2, static_cast<int>(b.params(lanes.front()).replace_fraction * n));
  for (int j = 0; j < m; ++j)
    b.assign_lane(lanes[static_cast<std::size_t>(order[static_cast<std::size_t>(n - 1 - j)])],
                  lanes[static_cast<std::size_t>(order[static_cast<std::size_t>(j)])]);
  for (int l : lanes) {
    const auto L = static_cast<std::size_t>(l);
    b.xchg_t0[L] = b.t[L];
    b.xchg_r0[L] = b.x[b.at(b.system().reward_row(), l)];
    b.exchange_due[L] = 0;
  }
}

namespace {

// The exchanges of the groups whose paused lanes all wait for one (a lane paused for a snapshot
// first reaches the exchange's hit). The lanes of a group not yet ready stay waiting.
void run_ready_exchanges(LearnerBatch& b) {
  std::map<int, std::vector<int>> paused;  // group -> its paused lanes, ascending
  for (int l = 0; l < b.lanes(); ++l)
    if (b.phase[static_cast<std::size_t>(l)] == LanePhase::paused) paused[b.group[static_cast<std::size_t>(l)]].push_back(l);
  for (const auto& [g, lanes] : paused) {
    const bool ready = std::all_of(lanes.begin(), lanes.end(), [&](int l) { return b.exchange_due[static_cast<std::size_t>(l)] != 0; });
    if (ready) exchange_lanes(b, lanes);
  }
}

std::vector<int> lanes_where(const LearnerBatch& b, bool (*pred)(const LearnerBatch&, std::size_t)) {
  std::vector<int> out;
  for (int l = 0; l < b.lanes(); ++l)
    if (pred(b, static_cast<std::size_t>(l))) out.push_back(l);
  return out;
}
}  // namespace

void train(LearnerBatch& batch, SegmentIntegrator& integrator, TraceSink* trace, TrainControl* control) {
  Learner learner(trace, control);
  if (!control || !control->resumed) {
    learner.start(batch);
    integrator.run(batch, learner);
  }
  while (true) {  // the batch stands still: every lane paused or done
    const std::vector<int> paused = lanes_where(batch, [](const LearnerBatch& b, std::size_t l) { return b.phase[l] == LanePhase::paused; });
    if (paused.empty()) return;
    const std::vector<int> due = lanes_where(batch, [](const LearnerBatch& b, std::size_t l) { return b.evaluation_due[l] != 0; });
    if (!due.empty()) run_due_evaluations(batch, due, integrator);
    for (int l : due) batch.evaluation_due[static_cast<std::size_t>(l)] = 0;
    if (control && learner.pausing()) {
      if (control->save) {
        control->save(batch);
        ++control->saves;
      }
      learner.saved();
      if (control->now && control->now->load()) {
        control->stopped = true;
        return;
      }
    }
    run_ready_exchanges(batch);
    for (int l : paused)
      if (!batch.exchange_due[static_cast<std::size_t>(l)]) batch.phase[static_cast<std::size_t>(l)] = batch.resume_phase[static_cast<std::size_t>(l)];
    integrator.run(batch, learner);
  }
}

}  // namespace hybridlearn
