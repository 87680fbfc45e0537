#pragma once
// results.csv of a sweep: one row per learner, sorted by learner index.
//
//   learner,point,trial,seed,<one column per grid key>,status,periodic,periodic_iterations,
//   greedy_rate,pct_reference,pct_bound,learning_hits,explore_hits,sim_time,integrator_steps,
//   rhs_evals,corner_fallbacks,steady,steady_iterations,hits_to_target[,wall_s],failure
//
// status is ok or failed; periodic / steady are the two convergence notions (docs/algorithm.md)
// and their _iterations are empty when not reached; hits_to_target is empty without checkpoints
// (learner.checkpoint_hits) or when the target was not held to the end; pct_reference / pct_bound are
// 100 * greedy_rate over the system's first / second reference rate (empty when it has none);
// wall_s is the wall time of the batch the learner ran in (shared by its lanes); failure is the
// reason a failed lane gives (CSV-quoted). Numbers are printed with 17 significant digits, so a
// row read back and written again is byte-identical.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/hybrid_system.hpp"

namespace hybridlearn {

std::vector<std::string> results_columns(const std::vector<std::string>& coord_names, bool wall_time);
std::string results_header(const std::vector<std::string>& coord_names, bool wall_time);  // no newline

// One row (with its newline) for learner `learner`.
std::string format_result_row(int learner, int point, int trial, const std::vector<std::string>& coords,
                              const LaneResult& r, const std::vector<ReferenceRate>& refs, bool wall_time);

// Splits one CSV line (RFC 4180 quoting, no embedded newlines). Throws Error on a bad quote.
std::vector<std::string> split_csv_line(const std::string& line);
std::string csv_quote(const std::string& field);  // quotes when the field holds , " or a space

struct ResultsTable {
  std::string header;               // the header line, without newline
  std::map<int, std::string> rows;  // learner index -> its row, newline included, byte-exact
};

// Reads and checks a results file: the header must equal `expected_header` (when not empty), each
// row must have every column, a learner index in [0, learner_count), no duplicates, numeric fields
// that parse, status ok|failed. Errors are ValidationError("FILE:LINE", reason). A missing file is
// an empty table when `missing_ok`.
ResultsTable read_results(const std::string& path, const std::string& expected_header, int learner_count,
                          bool missing_ok);
// The same from text (for the fuzz target).
ResultsTable parse_results(const std::string& text, const std::string& file, const std::string& expected_header,
                           int learner_count);

// Writes `contents` to `path` atomically: a temporary file in the same directory, fsync, rename.
// A crash leaves either the old file or the new one, never a torn one. Throws ValidationError.
void write_file_atomic(const std::string& path, const std::string& contents);

}  // namespace hybridlearn
