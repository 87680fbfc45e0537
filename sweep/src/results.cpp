#include "hybridlearn/sweep/results.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <limits>
#include <fstream>
#include <sstream>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {
namespace {

// The row's identity, before the result columns; the grid's coordinates follow the first of
// those (seed).
const std::vector<std::string> kIdentity = {"learner", "point", "trial"};

bool parse_index(const std::string& s, long long hi) {
  if (s.empty() || s.size() > 20) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  return errno == 0 && *end == '\0' && v >= 0 && v <= hi;
}

}  // namespace

std::vector<std::string> results_columns(const std::vector<std::string>& coord_names, bool wall_time) {
  std::vector<std::string> c = kIdentity;
  for (const ResultField* f : result_columns(wall_time)) {
    c.push_back(f->name);
    if (c.size() == kIdentity.size() + 1) c.insert(c.end(), coord_names.begin(), coord_names.end());
  }
  return c;
}

std::string results_markdown() {
  static const char* kKinds[] = {"unsigned integer", "ok or failed", "0 or 1", "integer", "integer or empty", "number",
                                 "number, empty when failed", "number or empty", "text", ""};
  std::string s = "| column | value | meaning |\n|---|---|---|\n";
  s += "| learner, point, trial | integer | the learner's index, grid point and trial |\n";
  for (const ResultField* f : result_columns(true)) {
    s += std::string("| ") + f->name + " | " + kKinds[static_cast<int>(f->kind)] + " | " + f->doc +
         (f->column == ResultColumn::timed ? " (with `output.wall_time`, the default)" : "") + " |\n";
    if (std::string(f->name) == "seed") s += "| one column per grid key | text | that key's value at the learner's grid point |\n";
  }
  return s;
}

void set_percentages(LaneResult& r, const std::vector<ReferenceRate>& refs) {
  auto pct = [&](std::size_t i) {
    return !r.failed() && refs.size() > i && refs[i].rate != 0 ? 100.0 * r.greedy_rate / refs[i].rate
                                                              : std::numeric_limits<double>::quiet_NaN();
  };
  r.pct_reference = pct(0);
  r.pct_bound = pct(1);
}

void set_ceiling(LaneResult& r, double ceiling) {
  r.ceiling = ceiling;
  r.pct_ceiling = !r.failed() && ceiling > 0 ? 100.0 * r.greedy_rate / ceiling : std::numeric_limits<double>::quiet_NaN();
}

std::string csv_quote(const std::string& f) {
  if (f.find_first_of(",\" \r\n") == std::string::npos) return f;
  std::string q = "\"";
  for (char ch : f) {
    if (ch == '\n' || ch == '\r') ch = ' ';  // one row per line
    if (ch == '"') q += '"';
    q += ch;
  }
  return q + "\"";
}

std::string results_header(const std::vector<std::string>& coord_names, bool wall_time) {
  std::string h;
  for (const auto& c : results_columns(coord_names, wall_time)) h += (h.empty() ? "" : ",") + csv_quote(c);
  return h;
}

std::string format_result_row(int learner, int point, int trial, const std::vector<std::string>& coords,
                              const LaneResult& r, bool wall_time) {
  std::string s = std::to_string(learner) + "," + std::to_string(point) + "," + std::to_string(trial);
  const std::vector<std::string> cells = result_cells(r, wall_time);
  for (std::size_t j = 0; j < cells.size(); ++j) {
    s += "," + csv_quote(cells[j]);
    if (j == 0)
      for (const auto& c : coords) s += "," + csv_quote(c);
  }
  return s + "\n";
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::size_t i = 0;
  while (true) {
    cur.clear();
    if (i < line.size() && line[i] == '"') {
      ++i;
      while (true) {
        if (i >= line.size()) throw Error("unterminated quoted field");
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            cur += '"';
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        cur += line[i++];
      }
      if (i < line.size() && line[i] != ',') throw Error("text after a closing quote");
    } else {
      while (i < line.size() && line[i] != ',') {
        if (line[i] == '"') throw Error("a quote inside an unquoted field");
        cur += line[i++];
      }
    }
    out.push_back(cur);
    if (i >= line.size()) break;
    ++i;  // the comma
  }
  return out;
}

LaneResult parse_result_row(const std::vector<std::string>& fields, std::size_t coord_count, bool wall_time) {
  const std::size_t first = kIdentity.size();
  if (fields.size() < first + 1 + coord_count) throw Error("has too few fields");
  std::vector<std::string> cells = {fields[first]};
  cells.insert(cells.end(), fields.begin() + static_cast<std::ptrdiff_t>(first + 1 + coord_count), fields.end());
  return parse_result_cells(cells, wall_time);
}

ResultsTable parse_results(const std::string& text, const std::string& file, const std::string& expected_header,
                           int learner_count) {
  ResultsTable t;
  std::size_t pos = 0;
  int line_no = 0;
  std::vector<std::string> columns;
  bool timed = false;
  std::size_t coord_count = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    ++line_no;
    const std::string where = file + ":" + std::to_string(line_no);
    if (nl == std::string::npos)
      throw ValidationError(where, "the last row has no newline (a truncated file; results.csv is written atomically, "
                                   "so it was cut by something else)");
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    if (line.find('\0') != std::string::npos || line.find('\r') != std::string::npos)
      throw ValidationError(where, "contains a NUL or carriage-return byte");
    if (line_no == 1) {
      if (!expected_header.empty() && line != expected_header)
        throw ValidationError(where, "header is '" + line.substr(0, 200) + "', expected '" + expected_header +
                                         "' (a results file of another configuration, or written by a hybridlearn whose columns differ: "
                                         "resume it with that version, or start a new --out)");
      t.header = line;
      try {
        columns = split_csv_line(line);
      } catch (const Error& e) {
        throw ValidationError(where, std::string("bad header: ") + e.what());
      }
      if (columns.size() < kIdentity.size() + result_columns(false).size() || columns[0] != "learner" ||
          columns.back() != "failure")
        throw ValidationError(where, "not a hybridlearn results header");
      timed = std::find(columns.begin(), columns.end(), "wall_s") != columns.end();
      coord_count = columns.size() - kIdentity.size() - result_columns(timed).size();
      continue;
    }
    std::vector<std::string> f;
    try {
      f = split_csv_line(line);
    } catch (const Error& e) {
      throw ValidationError(where, e.what());
    }
    if (f.size() != columns.size())
      throw ValidationError(where, "has " + std::to_string(f.size()) + " fields, the header has " +
                                       std::to_string(columns.size()));
    if (!parse_index(f[0], learner_count - 1L))
      throw ValidationError(where, "learner index '" + f[0].substr(0, 40) + "' is not an integer in [0, " +
                                       std::to_string(learner_count) + ")");
    const int learner = std::atoi(f[0].c_str());
    if (!parse_index(f[1], 1L << 31) || !parse_index(f[2], 1L << 31))
      throw ValidationError(where, "point or trial is not a non-negative integer");
    try {
      parse_result_row(f, coord_count, timed);
    } catch (const Error& e) {
      throw ValidationError(where, e.what());
    }
    if (!t.rows.emplace(learner, line + "\n").second)
      throw ValidationError(where, "learner " + std::to_string(learner) + " appears twice");
  }
  if (line_no == 0 && !expected_header.empty()) throw ValidationError(file, "empty results file (no header)");
  return t;
}

ResultsTable read_results(const std::string& path, const std::string& expected_header, int learner_count,
                          bool missing_ok) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (missing_ok && errno == ENOENT) return {};
    throw ValidationError(path, std::string("cannot read: ") + std::strerror(errno));
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_results(ss.str(), path, expected_header, learner_count);
}

void write_file_atomic(const std::string& path, const std::string& contents) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw ValidationError(path, std::string("cannot write: ") + std::strerror(errno));
  std::size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw ValidationError(path, std::string("write failed: ") + std::strerror(err));
    }
    done += static_cast<std::size_t>(n);
  }
  // Closed whether or not fsync succeeded (a failed fsync used to leak the descriptor).
  const int sync_err = ::fsync(fd) == 0 ? 0 : errno;
  const int close_err = ::close(fd) == 0 ? 0 : errno;
  if (sync_err != 0 || close_err != 0) {
    ::unlink(tmp.c_str());
    throw ValidationError(path, std::string("write failed: ") + std::strerror(sync_err != 0 ? sync_err : close_err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw ValidationError(path, std::string("cannot rename the temporary file into place: ") + std::strerror(err));
  }
}

}  // namespace hybridlearn
