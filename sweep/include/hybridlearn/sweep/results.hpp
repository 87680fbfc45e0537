#pragma once
// results.csv of a sweep: one row per learner, sorted by learner index.
//
//   learner,point,trial,seed,<one column per grid key>,<the other result columns>
//
// The result columns, their order, kinds, empty cells and meanings are the list in
// core/result.hpp (HYBRIDLEARN_RESULT_FIELDS; `hybridlearn help columns` prints it, and
// docs/sweeps.md's table is that output). Numbers are printed with 17 significant digits, so a row
// read back and written again is byte-identical.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/hybrid_system.hpp"

namespace hybridlearn {

// The columns as a markdown table (`hybridlearn help columns`, docs/sweeps.md).
std::string results_markdown();
std::vector<std::string> results_columns(const std::vector<std::string>& coord_names, bool wall_time);
std::string results_header(const std::vector<std::string>& coord_names, bool wall_time);  // no newline

// pct_reference / pct_bound: 100 greedy_rate over the system's first / second reference rate
// (NaN, an empty cell, when it has none or the learner failed).
void set_percentages(LaneResult& r, const std::vector<ReferenceRate>& refs);
// ceiling and pct_ceiling (a ceiling <= 0 gives no percentage).
void set_ceiling(LaneResult& r, double ceiling);
// One row (with its newline) for learner `learner` (set_percentages first).
std::string format_result_row(int learner, int point, int trial, const std::vector<std::string>& coords,
                              const LaneResult& r, bool wall_time);
// A row's fields (split_csv_line) back into the result: checked against every column's kind.
// Throws Error naming the column.
LaneResult parse_result_row(const std::vector<std::string>& fields, std::size_t coord_count, bool wall_time);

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
