#pragma once
// LaneResult: what one learner reports when it is finished, declared once in
// HYBRIDLEARN_RESULT_FIELDS below, as the batch's buffers are in batch.hpp. The struct's members,
// results.csv's columns and their order, the row writer, the reader that validates and parses a
// row back (resume, merge, MPI, Python), the save file's result record, the numpy dtypes and the
// docs table (`hybridlearn help columns`) all come from that one list. A new result is one line
// there plus the code that computes it.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace hybridlearn {

enum class LearnerStatus : std::uint8_t { ok, failed };

// How a field is stored in memory, written to results.csv, checked when read back and typed in
// numpy. An empty cell is never a number: a field that can be absent says how, below.
//   seed    std::uint64_t         decimal                       numpy u8
//   status  LearnerStatus         ok | failed                   numpy object (str)
//   flag    bool                  0 | 1                         numpy i8
//   count   long                  integer >= 0                  numpy i8
//   hits    long (-1: none)       integer >= 0, or empty        numpy f8 NaN / pandas Int64 <NA>
//   real    double                %.17g                         numpy f8
//   rate    double                %.17g; empty when failed      numpy f8 NaN
//   maybe   double (NaN: none)    %.17g, or empty               numpy f8 NaN
//   text    std::string           CSV-quoted                    numpy object (str)
//   rates   std::vector<double>   not a column                  -
enum class ResultKind : std::uint8_t { seed, status, flag, count, hits, real, rate, maybe, text, rates };

// Where a field appears: always a results.csv column; a column only with [output] wall_time; never
// one (kept in memory and, with a save slot, in save files).
enum class ResultColumn : std::uint8_t { always, timed, never };

// THE list of a learner's results: X(name, C++ type, kind, column, save slot, doc). The list's
// order is results.csv's column order (the grid's coordinates follow `seed`; learner, point and
// trial, the row's identity, precede it). A hits field named F_iterations beside a flag F is a
// count exactly when F is 1. `save` is the field's place in a save file's result
// record (core/src/batch_io.cpp; -1: not saved): the record keeps its historic order, so a state
// written by an earlier build still loads. A new saved field takes the next slot and bumps
// kBatchStateVersion.
#define HYBRIDLEARN_RESULT_FIELDS(X)                                                                                \
  X(seed, std::uint64_t, seed, always, 0, "the learner's seed")                                                   \
  X(status, LearnerStatus, status, always, 18,                                                                    \
    "failed after an integration failure or a non-finite state in that lane (the reason is in `failure`)")   \
  X(periodic, bool, flag, always, 1, "1 when the greedy choices settled into the converged (periodic) exploit streak within `max_hits`") \
  X(periodic_iterations, long, hits, always, 2, "the learning hits before that streak; empty when not periodic")   \
  X(greedy_rate, double, rate, always, 5,                                                                        \
    "long-run reward rate of the final greedy policy (boundaries frozen, no exploration)")     \
  X(pct_reference, double, maybe, always, -1,                                                                       \
    "100 greedy_rate / the system's first reference rate (Brockett: the sinusoid (12), rate 1); empty when it has none") \
  X(pct_bound, double, maybe, always, -1,                                                                           \
    "100 greedy_rate / the system's second reference rate (Brockett: the 1.0603 unit-speed bound); empty when it has none") \
  X(learning_hits, long, count, always, 3, "hits spent learning (post-convergence learning and tuning included)")  \
  X(explore_hits, long, count, always, 4, "of them, hits after an exploration")                                  \
  X(sim_time, double, real, always, 6, "simulated time at the end")                                              \
  X(integrator_steps, long, count, always, 7, "integrator steps")                                                \
  X(rhs_evals, long, count, always, 8, "right-hand side evaluations")                                            \
  X(corner_fallbacks, long, count, always, 9, "hits where no valid controller pointed inward at every nearby face") \
  X(steady, bool, flag, always, 14,                                                                              \
    "1 when two consecutive quiet windows gained reward at agreeing rates (docs/algorithm.md, \"Steady\")")        \
  X(steady_iterations, long, hits, always, 15, "the first hit of the first of those windows; empty when not steady") \
  X(best_window_rate, double, maybe, always, 20,                                                                 \
    "the highest reward rate over a learning window of `learner.rate_window` hits (windows aligned at its "       \
    "multiples); empty before the first window ends")                                                            \
  X(low_window_after_steady, double, maybe, always, 21,                                                          \
    "the lowest such window rate among the windows that start once the learner is steady: how well it holds its " \
    "gait; empty when not steady, or before such a window ends")                                                 \
  X(ceiling, double, maybe, always, -1,                                                                          \
    "with `search.ceiling`: the rate of the best policy a search found for this learner's problem (its ceiling, " \
    "docs/algorithm.md); empty without, or when every candidate failed")                                                                       \
  X(pct_ceiling, double, maybe, always, -1, "100 greedy_rate / ceiling; empty without a ceiling, or when failed") \
  X(hits_to_target, long, hits, always, 17,                                                                      \
    "with `learner.evaluate_every` > 0: the first evaluation (in learning hits) from which every later one and "  \
    "greedy_rate reach `learner.target_rate`; empty when that never holds to the end, or without evaluations")     \
  X(wall_s, double, real, timed, -1, "wall time in seconds of the batch the learner ran in (its lanes share it)") \
  X(failure, std::string, text, always, 19, "why the lane failed (empty when it did not), CSV-quoted")            \
  X(tune_trials, long, count, never, 10, "cycle tuning: parameter moves measured")                               \
  X(tune_accepted, long, count, never, 11, "... and kept")                                                       \
  X(tune_rate, double, real, never, 12, "the last kept cycle rate the tuning measured (0: no tuning)")           \
  X(tune_start, long, hits, never, 13, "learning hit at which tuning began (-1: never)")                          \
  X(evaluation_rates, std::vector<double>, rates, never, 16,                                                     \
    "the frozen greedy rate at learning hits evaluate_every, 2 evaluate_every, ... (a failed evaluation: NaN)")  \
  X(finished, bool, flag, never, -1, "the learner ran (false: cancelled before it started)")

// A field's value before anything is known: -1 hits, NaN percentages; otherwise zero, false, ok or empty.
template <class T, ResultKind K>
T result_initial() {
  if constexpr (K == ResultKind::hits) return -1;
  else if constexpr (K == ResultKind::maybe) return std::numeric_limits<T>::quiet_NaN();
  else return T{};
}

struct LaneResult {
#define HYBRIDLEARN_DECLARE_RESULT(name, type, kind, column, save, doc) type name = result_initial<type, ResultKind::kind>();
  HYBRIDLEARN_RESULT_FIELDS(HYBRIDLEARN_DECLARE_RESULT)
#undef HYBRIDLEARN_DECLARE_RESULT

  bool failed() const noexcept { return status == LearnerStatus::failed; }

  // Calls f(name, member, kind, column, save) for every field, in the list's order.
  template <class F>
  void for_each_field(F&& f) { visit(*this, f); }
  template <class F>
  void for_each_field(F&& f) const { visit(*this, f); }

 private:
  template <class Self, class F>
  static void visit(Self& self, F& f) {
#define HYBRIDLEARN_VISIT_RESULT(name, type, kind, column, save, doc) \
  f(#name, self.name, ResultKind::kind, ResultColumn::column, save);
    HYBRIDLEARN_RESULT_FIELDS(HYBRIDLEARN_VISIT_RESULT)
#undef HYBRIDLEARN_VISIT_RESULT
  }
};

// One field of the list, for code that walks it without a LaneResult (headers, docs, dtypes).
struct ResultField {
  const char* name;
  ResultKind kind;
  ResultColumn column;
  int save;
  const char* doc;
};
const std::vector<ResultField>& result_fields();

// The result columns of results.csv (with wall_s when `timed`), in order.
std::vector<const ResultField*> result_columns(bool timed);
// A row's result cells, in result_columns' order (not CSV-quoted), and the reverse: the parser
// checks each cell against its kind and the row's rules (periodic_iterations is a count exactly
// when periodic is 1, steady_iterations when steady is 1) and throws Error naming the column.
std::vector<std::string> result_cells(const LaneResult& r, bool timed);
LaneResult parse_result_cells(const std::vector<std::string>& cells, bool timed);

// Checks the list itself (names unique, save slots 0..n-1 each once); the tests call it.
void check_result_fields();

}  // namespace hybridlearn
