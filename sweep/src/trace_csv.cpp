#include "hybridlearn/sweep/trace_csv.hpp"

#include <cerrno>
#include <cstring>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {
namespace {
// Keeps the cause of the first failed stdio call: by close() errno belongs to other calls.
void note(int rc, int& err) {
  if (rc < 0 && err == 0) err = errno != 0 ? errno : EIO;
}
}  // namespace

CsvTrace::CsvTrace(const std::string& path, int lane, const std::string& culprit) : path_(path), lane_(lane) {
  f_ = std::fopen(path.c_str(), "w");
  if (!f_) throw ValidationError(culprit, "cannot write '" + path + "': " + std::strerror(errno));
}

CsvTrace::~CsvTrace() {
  if (f_) std::fclose(f_);
}

void CsvTrace::row(const TraceRow& r) {
  if (!header_) {
    note(std::fputs("hit,t", f_), err_);
    for (int j = 0; j < r.n_internal; ++j) note(std::fprintf(f_, ",x_I%d", j + 1), err_);
    for (int j = 0; j < r.n_external; ++j) note(std::fprintf(f_, ",x_E%d", j + 1), err_);
    note(std::fputs(",reward,xi,beta,sigma2,explore,phase\n", f_), err_);
    header_ = true;
  }
  note(std::fprintf(f_, "%ld,%.17g", r.hit, r.t), err_);
  for (int j = 0; j < r.n_internal + r.n_external; ++j) note(std::fprintf(f_, ",%.17g", r.x[j]), err_);
  note(std::fprintf(f_, ",%.17g,%d,%d,%.17g,%d,%s\n", r.reward, r.xi, r.beta, r.sigma2, r.explore ? 1 : 0,
                    r.evaluating ? "eval" : "learn"),
       err_);
}

void CsvTrace::close() {
  if (!f_) return;
  note(std::fflush(f_), err_);
  const bool bad = std::ferror(f_) != 0;
  note(std::fclose(f_), err_);  // a failed close (e.g. EIO on NFS) loses the data too
  f_ = nullptr;
  if (bad || err_ != 0)
    throw Error("trace: writing '" + path_ + "' failed" + (err_ != 0 ? std::string(": ") + std::strerror(err_) : ""));
}

}  // namespace hybridlearn
