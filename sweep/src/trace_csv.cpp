#include "hybridlearn/sweep/trace_csv.hpp"

#include <cerrno>
#include <cstring>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {

CsvTrace::CsvTrace(const std::string& path, int lane, const std::string& culprit) : path_(path), lane_(lane) {
  f_ = std::fopen(path.c_str(), "w");
  if (!f_) throw ValidationError(culprit, "cannot write '" + path + "': " + std::strerror(errno));
}

CsvTrace::~CsvTrace() {
  if (f_) std::fclose(f_);
}

void CsvTrace::row(const TraceRow& r) {
  if (!header_) {
    std::fputs("hit,t", f_);
    for (int j = 0; j < r.n_internal; ++j) std::fprintf(f_, ",x_I%d", j + 1);
    for (int j = 0; j < r.n_external; ++j) std::fprintf(f_, ",x_E%d", j + 1);
    std::fputs(",reward,xi,beta,sigma2,explore,phase\n", f_);
    header_ = true;
  }
  std::fprintf(f_, "%ld,%.17g", r.hit, r.t);
  for (int j = 0; j < r.n_internal + r.n_external; ++j) std::fprintf(f_, ",%.17g", r.x[j]);
  std::fprintf(f_, ",%.17g,%d,%d,%.17g,%d,%s\n", r.reward, r.xi, r.beta, r.sigma2, r.explore ? 1 : 0,
               r.evaluating ? "eval" : "learn");
}

void CsvTrace::close() {
  if (!f_) return;
  const bool bad = std::ferror(f_) != 0;
  const int rc = std::fclose(f_);
  f_ = nullptr;
  if (bad || rc != 0) throw Error("trace: writing '" + path_ + "' failed");
}

}  // namespace hybridlearn
