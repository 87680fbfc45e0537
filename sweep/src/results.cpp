#include "hybridlearn/sweep/results.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "hybridlearn/core/error.hpp"

namespace hybridlearn {
namespace {

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

const std::vector<std::string> kBefore = {"learner", "point", "trial", "seed"};
const std::vector<std::string> kAfter = {"status",        "periodic",     "periodic_iterations", "greedy_rate",
                                         "pct_reference", "pct_bound",    "learning_hits",    "explore_hits",
                                         "sim_time",      "integrator_steps", "rhs_evals",    "corner_fallbacks",
                                         "steady",        "steady_iterations", "hits_to_target"};
// The steady pair and hits_to_target come last of kAfter: 0/1 and a hit count exactly when
// steady, then a hit count or empty.
constexpr std::size_t kTailColumns = 3;

bool parse_int(const std::string& s, long long lo, long long hi) {
  if (s.empty() || s.size() > 20) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  return errno == 0 && *end == '\0' && v >= lo && v <= hi;
}
bool parse_uint(const std::string& s) {
  if (s.empty() || s.size() > 20 || s[0] == '-' || s[0] == '+') return false;
  char* end = nullptr;
  errno = 0;
  std::strtoull(s.c_str(), &end, 10);
  return errno == 0 && *end == '\0';
}
bool parse_real(const std::string& s) {
  if (s.empty() || s.size() > 40) return false;
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return *end == '\0';
}

}  // namespace

std::vector<std::string> results_columns(const std::vector<std::string>& coord_names, bool wall_time) {
  std::vector<std::string> c = kBefore;
  c.insert(c.end(), coord_names.begin(), coord_names.end());
  c.insert(c.end(), kAfter.begin(), kAfter.end());
  if (wall_time) c.push_back("wall_s");
  c.push_back("failure");
  return c;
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
                              const LaneResult& r, const std::vector<ReferenceRate>& refs, bool wall_time) {
  std::string s = std::to_string(learner) + "," + std::to_string(point) + "," + std::to_string(trial) + "," +
                  std::to_string(r.seed);
  for (const auto& c : coords) s += "," + csv_quote(c);
  s += r.failed ? ",failed" : ",ok";
  s += r.converged ? ",1" : ",0";
  s += "," + (r.converged ? std::to_string(r.iterations) : std::string());
  s += "," + (r.failed ? std::string() : num(r.greedy_rate));
  for (std::size_t i = 0; i < 2; ++i)
    s += "," + (!r.failed && refs.size() > i && refs[i].rate != 0 ? num(100.0 * r.greedy_rate / refs[i].rate)
                                                                  : std::string());
  s += "," + std::to_string(r.learning_hits) + "," + std::to_string(r.explore_hits) + "," + num(r.sim_time) + "," +
       std::to_string(r.integrator_steps) + "," + std::to_string(r.rhs_evals) + "," +
       std::to_string(r.corner_fallbacks);
  s += r.steady ? ",1," + std::to_string(r.steady_iterations) : ",0,";
  s += "," + (r.hits_to_target >= 0 ? std::to_string(r.hits_to_target) : std::string());
  if (wall_time) s += "," + num(r.wall_time);
  s += "," + csv_quote(r.failure) + "\n";
  return s;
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

ResultsTable parse_results(const std::string& text, const std::string& file, const std::string& expected_header,
                           int learner_count) {
  ResultsTable t;
  std::size_t pos = 0;
  int line_no = 0;
  std::vector<std::string> columns;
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
      if (columns.size() < kBefore.size() + kAfter.size() + 1 || columns[0] != "learner" || columns.back() != "failure")
        throw ValidationError(where, "not a hybridlearn results header");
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
    if (!parse_int(f[0], 0, learner_count - 1L))
      throw ValidationError(where, "learner index '" + f[0].substr(0, 40) + "' is not an integer in [0, " +
                                       std::to_string(learner_count) + ")");
    const int learner = std::atoi(f[0].c_str());
    if (!parse_int(f[1], 0, 1L << 31) || !parse_int(f[2], 0, 1L << 31) || !parse_uint(f[3]))
      throw ValidationError(where, "point, trial or seed is not a non-negative integer");
    const std::size_t k = columns.size() - kAfter.size() - 1 - (columns[columns.size() - 2] == "wall_s" ? 1 : 0);
    const std::string& status = f[k];
    if (status != "ok" && status != "failed") throw ValidationError(where, "status '" + status.substr(0, 40) + "' is not ok or failed");
    if (f[k + 1] != "0" && f[k + 1] != "1") throw ValidationError(where, "periodic must be 0 or 1");
    if ((f[k + 1] == "1") != !f[k + 2].empty() || (!f[k + 2].empty() && !parse_int(f[k + 2], 0, 1LL << 62)))
      throw ValidationError(where, "periodic_iterations must be an integer exactly when periodic is 1");
    for (std::size_t j = k + 3; j < k + 6; ++j)
      if (!f[j].empty() && !parse_real(f[j])) throw ValidationError(where, "column " + columns[j] + " is not a number");
    for (std::size_t j = k + 6; j < k + kAfter.size() - kTailColumns; ++j) {
      const bool ok = columns[j] == "sim_time" ? parse_real(f[j]) : parse_int(f[j], 0, 1LL << 62);
      if (!ok) throw ValidationError(where, "column " + columns[j] + " is not a number");
    }
    const std::size_t st = k + kAfter.size() - kTailColumns;
    if (f[st] != "0" && f[st] != "1") throw ValidationError(where, "steady must be 0 or 1");
    if ((f[st] == "1") != !f[st + 1].empty() || (!f[st + 1].empty() && !parse_int(f[st + 1], 0, 1LL << 62)))
      throw ValidationError(where, "steady_iterations must be an integer exactly when steady is 1");
    if (!f[st + 2].empty() && !parse_int(f[st + 2], 0, 1LL << 62))
      throw ValidationError(where, "hits_to_target must be empty or a non-negative integer");
    if (columns[columns.size() - 2] == "wall_s" && !parse_real(f[f.size() - 2]))
      throw ValidationError(where, "column wall_s is not a number");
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
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw ValidationError(path, std::string("write failed: ") + std::strerror(err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw ValidationError(path, std::string("cannot rename the temporary file into place: ") + std::strerror(err));
  }
}

}  // namespace hybridlearn
