// Storage-fault injection for the process-level tests (tests/faults/storage_faults_inject.sh,
// docs/reliability.md "Storage faults"): an LD_PRELOAD library that makes the n-th call of one
// file operation fail with a chosen errno, as a full disk (ENOSPC) or a failing device (EIO)
// would, and only for files under one directory, so the dynamic loader, stdout and stderr are
// never touched.
//
//   HL_FAULT_DIR=DIR          only paths under DIR count (required; nothing is counted without it)
//   HL_FAULT_OP=OP            write | fsync | rename | open | close
//                               write:  write, pwrite, writev, pwritev and stdio's buffer flushes
//                               fsync:  fsync, fdatasync;  rename: rename, renameat, renameat2
//                               open:   open/openat/creat/fopen for writing;  close: close, fclose
//   HL_FAULT_N=n              the 1-based count of that op (on paths under DIR) that fails
//   HL_FAULT_ERRNO=E          ENOSPC | EIO | EDQUOT | EFBIG | EROFS | ENOMEM | a number (default ENOSPC)
//   HL_FAULT_MATCH=TEXT       count only paths containing TEXT (e.g. /snapshots/) (optional)
//   HL_FAULT_STICKY=1         fail every call of OP from the n-th on, not only the n-th (a disk
//                             that stays full)
//   HL_FAULT_SHORT=1          (write) the n-th write() writes only the first half of its buffer
//                             and returns that count; the next write under DIR then fails (how a
//                             disk that fills up mid-write answers)
//   HL_FAULT_FIRED_FILE=F     append "OP n ERRNO PATH" to F when a fault is injected
//   HL_FAULT_COUNT_ONLY=1     fail nothing; at exit write "OP COUNT" lines to HL_FAULT_COUNT_FILE
//   HL_FAULT_LOG=F            append "OP n PATH" to F for every counted call (to map n to files)
//
// A failed write, fsync or rename does nothing and returns -1 with errno set (a real ENOSPC
// may also write part of the buffer first; the program must handle both the same way). A failed
// close closes the descriptor first, as Linux does. A stdio stream opened for writing under DIR
// is rebuilt on fopencookie, so that its buffer flushes (which glibc does with internal calls a
// preloaded write() never sees) go through the wrapped write; streams libstdc++ opens (fstream
// needs a real fileno) keep the plain stream, whose writes libstdc++ makes with write(). So a
// C stream under DIR has no descriptor (fileno() gives -1): fine for the program's trace files,
// which only fprintf, fflush and fclose.
//
// Build: g++ -shared -fPIC -O1 -o fault_shim.so fault_shim.cpp -ldl   (CMake: tests/CMakeLists.txt)
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <dlfcn.h>
#include <fcntl.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <mutex>
#include <string>
#include <unordered_map>

namespace {

enum Op { kOpen, kWrite, kFsync, kRename, kClose, kOps };
const char* const kOpNames[kOps] = {"open", "write", "fsync", "rename", "close"};

template <class F>
F real(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

using open_t = int (*)(const char*, int, ...);
using openat_t = int (*)(int, const char*, int, ...);
using write_t = ssize_t (*)(int, const void*, size_t);
using pwrite_t = ssize_t (*)(int, const void*, size_t, off_t);
using writev_t = ssize_t (*)(int, const struct iovec*, int);
using pwritev_t = ssize_t (*)(int, const struct iovec*, int, off_t);
using fd_t = int (*)(int);
using rename_t = int (*)(const char*, const char*);
using renameat_t = int (*)(int, const char*, int, const char*);
using renameat2_t = int (*)(int, const char*, int, const char*, unsigned);
using fopen_t = FILE* (*)(const char*, const char*);
using fclose_t = int (*)(FILE*);

struct Config {
  bool active = false;      // HL_FAULT_DIR set
  bool count_only = false;
  bool sticky = false;
  bool short_write = false;
  int op = -1;              // the op to fail
  long n = 0;               // its 1-based count
  int err = ENOSPC;
  std::string dir, dir_real, match, fired_file, count_file, log_file;
};

std::mutex g_mutex;  // constexpr-constructed: usable before this library's constructors run
long g_counts[kOps] = {};
bool g_fail_next_write = false;  // HL_FAULT_SHORT: the short write came, the next write fails

// Function-local statics, so that a call that comes before this library is initialised still works,
// on the heap and never destroyed, so that they outlive every exit handler (write_counts included).
const Config& config() {
  static const Config* const c = new Config([] {
    Config c;
    const char* dir = getenv("HL_FAULT_DIR");
    if (!dir || !*dir) return c;
    c.active = true;
    c.dir = dir;
    while (c.dir.size() > 1 && c.dir.back() == '/') c.dir.pop_back();
    char buf[PATH_MAX];
    if (realpath(c.dir.c_str(), buf)) c.dir_real = buf;
    if (const char* m = getenv("HL_FAULT_MATCH")) c.match = m;
    if (const char* f = getenv("HL_FAULT_FIRED_FILE")) c.fired_file = f;
    if (const char* f = getenv("HL_FAULT_COUNT_FILE")) c.count_file = f;
    if (const char* f = getenv("HL_FAULT_LOG")) c.log_file = f;
    const char* co = getenv("HL_FAULT_COUNT_ONLY");
    c.count_only = co && *co && strcmp(co, "0") != 0;
    const char* st = getenv("HL_FAULT_STICKY");
    c.sticky = st && *st && strcmp(st, "0") != 0;
    const char* sh = getenv("HL_FAULT_SHORT");
    c.short_write = sh && *sh && strcmp(sh, "0") != 0;
    if (const char* op = getenv("HL_FAULT_OP"))
      for (int i = 0; i < kOps; ++i)
        if (strcmp(op, kOpNames[i]) == 0) c.op = i;
    if (const char* n = getenv("HL_FAULT_N")) c.n = strtol(n, nullptr, 10);
    if (const char* e = getenv("HL_FAULT_ERRNO")) {
      static const struct { const char* name; int value; } kErrnos[] = {
          {"ENOSPC", ENOSPC}, {"EIO", EIO}, {"EDQUOT", EDQUOT}, {"EFBIG", EFBIG},
          {"EROFS", EROFS},   {"ENOMEM", ENOMEM}, {"EINTR", EINTR}, {"EACCES", EACCES}};
      c.err = 0;
      for (const auto& k : kErrnos)
        if (strcmp(e, k.name) == 0) c.err = k.value;
      if (c.err == 0) c.err = static_cast<int>(strtol(e, nullptr, 10));
      if (c.err <= 0) c.err = ENOSPC;
    }
    return c;
  }());
  return *c;
}

std::unordered_map<int, std::string>& fds() {  // descriptors opened under the directory, by path
  static auto* m = new std::unordered_map<int, std::string>;  // never destroyed: used until exit
  return *m;
}

// Appends one line to a file with the real calls (never counted, never failed).
void append_line(const std::string& file, const std::string& line) {
  static const auto ropen = real<open_t>("open");
  static const auto rwrite = real<write_t>("write");
  static const auto rclose = real<fd_t>("close");
  if (file.empty()) return;
  const int fd = ropen(file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return;
  if (rwrite(fd, line.data(), line.size()) < 0) { /* a log line lost: nothing to do */ }
  rclose(fd);
}

// `path` made absolute against `dirfd` (lexically: "." and empty components dropped).
std::string absolute(int dirfd, const char* path) {
  std::string p;
  if (path[0] == '/') {
    p = path;
  } else {
    char buf[PATH_MAX];
    if (dirfd == AT_FDCWD) {
      if (!getcwd(buf, sizeof buf)) return path;
      p = buf;
    } else {
      const std::string link = "/proc/self/fd/" + std::to_string(dirfd);
      const ssize_t n = readlink(link.c_str(), buf, sizeof buf - 1);
      if (n < 0) return path;
      p.assign(buf, static_cast<size_t>(n));
    }
    p += "/";
    p += path;
  }
  std::string out;
  size_t i = 0;
  while (i < p.size()) {
    size_t j = p.find('/', i);
    if (j == std::string::npos) j = p.size();
    const std::string part = p.substr(i, j - i);
    if (!part.empty() && part != ".") out += "/" + part;
    i = j + 1;
  }
  return out.empty() ? "/" : out;
}

bool under(const std::string& dir, const std::string& p) {
  return !dir.empty() && p.size() > dir.size() && p.compare(0, dir.size(), dir) == 0 && p[dir.size()] == '/';
}

// The absolute path when it is one the shim watches, else "".
std::string watched(int dirfd, const char* path) {
  const Config& c = config();
  if (!c.active || !path) return {};
  const std::string p = absolute(dirfd, path);
  if (!under(c.dir, p) && !under(c.dir_real, p)) return {};
  return p;
}

bool matches(const std::string& path) {
  const Config& c = config();
  return c.match.empty() || path.find(c.match) != std::string::npos;
}

enum Verdict { kPass, kFail, kShort };

// Counts one call of `op` on `path`: kFail when this call is to fail (errno is then set), kShort
// when it is HL_FAULT_SHORT's short write (which write() alone makes: the other calls fail).
Verdict verdict(Op op, const std::string& path) {
  const Config& c = config();
  if (!c.active || !matches(path)) return kPass;
  long k;
  bool pending = false;
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    k = ++g_counts[op];
    if (op == kWrite && g_fail_next_write) {
      pending = true;
      g_fail_next_write = false;
    }
  }
  if (!c.log_file.empty()) append_line(c.log_file, std::string(kOpNames[op]) + " " + std::to_string(k) + " " + path + "\n");
  if (c.count_only || c.op != op) return kPass;
  if (!pending && !(k == c.n || (c.sticky && k > c.n))) return kPass;
  if (c.short_write && op == kWrite && k == c.n) {
    append_line(c.fired_file, std::string("write ") + std::to_string(k) + " short " + path + "\n");
    std::lock_guard<std::mutex> lock(g_mutex);
    g_fail_next_write = true;
    return kShort;
  }
  append_line(c.fired_file, std::string(kOpNames[op]) + " " + std::to_string(k) + " " + std::to_string(c.err) + " " + path + "\n");
  errno = c.err;
  return kFail;
}

bool fault(Op op, const std::string& path) { return verdict(op, path) != kPass; }

std::string tracked(int fd) {
  std::lock_guard<std::mutex> lock(g_mutex);
  auto it = fds().find(fd);
  return it == fds().end() ? std::string() : it->second;
}

void track(int fd, const std::string& path) {
  if (fd < 0 || path.empty()) return;
  std::lock_guard<std::mutex> lock(g_mutex);
  fds()[fd] = path;
}

std::string untrack(int fd) {
  std::lock_guard<std::mutex> lock(g_mutex);
  auto it = fds().find(fd);
  if (it == fds().end()) return {};
  std::string p = std::move(it->second);
  fds().erase(it);
  return p;
}

bool writes(int flags) { return (flags & (O_WRONLY | O_RDWR | O_CREAT | O_TRUNC | O_APPEND)) != 0; }

int do_openat(int dirfd, const char* path, int flags, mode_t mode, bool at) {
  static const auto ropen = real<open_t>("open");
  static const auto ropenat = real<openat_t>("openat");
  const std::string p = watched(dirfd, path);
  if (!p.empty() && writes(flags) && fault(kOpen, p)) return -1;
  const int fd = at ? ropenat(dirfd, path, flags, mode) : ropen(path, flags, mode);
  if (!p.empty()) track(fd, p);
  else if (fd >= 0) untrack(fd);  // a number reused after a close the shim did not see
  return fd;
}

mode_t mode_arg(int flags, va_list ap) {
  return (flags & O_CREAT) || (flags & O_TMPFILE) == O_TMPFILE ? static_cast<mode_t>(va_arg(ap, int)) : 0;
}

ssize_t do_write(int fd, const void* buf, size_t n) {
  static const auto rwrite = real<write_t>("write");
  const std::string p = tracked(fd);
  const Verdict v = p.empty() ? kPass : verdict(kWrite, p);
  if (v == kFail) return -1;
  return rwrite(fd, buf, v == kShort ? (n + 1) / 2 : n);
}

// A stdio stream under the directory: its flushes are write() calls on a real descriptor.
struct Cookie {
  int fd;
};

ssize_t cookie_write(void* c, const char* buf, size_t n) {
  const int fd = static_cast<Cookie*>(c)->fd;
  size_t done = 0;
  while (done < n) {
    const ssize_t k = do_write(fd, buf + done, n - done);
    if (k < 0) {
      if (errno == EINTR) continue;
      return done > 0 ? static_cast<ssize_t>(done) : -1;
    }
    done += static_cast<size_t>(k);
  }
  return static_cast<ssize_t>(done);
}

ssize_t cookie_read(void* c, char* buf, size_t n) { return read(static_cast<Cookie*>(c)->fd, buf, n); }

int cookie_seek(void* c, off64_t* off, int whence) {
  const off64_t r = lseek64(static_cast<Cookie*>(c)->fd, *off, whence);
  if (r < 0) return -1;
  *off = r;
  return 0;
}

int cookie_close(void* c) {
  const int fd = static_cast<Cookie*>(c)->fd;
  delete static_cast<Cookie*>(c);
  return close(fd);  // the wrapped close: counted, and it may fail
}

int fopen_flags(const char* mode) {
  int f = 0;
  switch (mode[0]) {
    case 'r': f = O_RDONLY; break;
    case 'w': f = O_WRONLY | O_CREAT | O_TRUNC; break;
    case 'a': f = O_WRONLY | O_CREAT | O_APPEND; break;
    default: return -1;
  }
  for (const char* m = mode + 1; *m; ++m) {
    if (*m == '+') f = (f & ~(O_RDONLY | O_WRONLY)) | O_RDWR;
    if (*m == 'x') f |= O_EXCL;
    if (*m == 'e') f |= O_CLOEXEC;
  }
  return f;
}

bool from_libstdcxx(void* caller) {
  Dl_info info;
  return dladdr(caller, &info) != 0 && info.dli_fname && strstr(info.dli_fname, "libstdc++") != nullptr;
}

FILE* do_fopen(const char* path, const char* mode, const char* real_name, void* caller) {
  const auto rfopen = real<fopen_t>(real_name);
  const std::string p = watched(AT_FDCWD, path);
  const int flags = p.empty() || !mode ? -1 : fopen_flags(mode);
  if (flags < 0 || !writes(flags)) return rfopen(path, mode);  // not ours, or read only
  if (from_libstdcxx(caller)) {  // fstream: a plain stream, its descriptor watched
    if (fault(kOpen, p)) return nullptr;
    FILE* f = rfopen(path, mode);
    if (f) track(fileno(f), p);
    return f;
  }
  const int fd = do_openat(AT_FDCWD, path, flags, 0666, false);
  if (fd < 0) return nullptr;
  cookie_io_functions_t io = {cookie_read, cookie_write, cookie_seek, cookie_close};
  FILE* f = fopencookie(new Cookie{fd}, mode, io);
  if (!f) {
    const int e = errno;
    close(fd);
    errno = e;
  }
  return f;
}

__attribute__((destructor)) void write_counts() {
  const Config& c = config();
  if (!c.active || !c.count_only || c.count_file.empty()) return;
  std::string s;
  for (int i = 0; i < kOps; ++i) s += std::string(kOpNames[i]) + " " + std::to_string(g_counts[i]) + "\n";
  static const auto ropen = real<open_t>("open");
  static const auto rwrite = real<write_t>("write");
  static const auto rclose = real<fd_t>("close");
  const int fd = ropen(c.count_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return;
  if (rwrite(fd, s.data(), s.size()) < 0) { /* nothing to do */ }
  rclose(fd);
}

}  // namespace

// Exported whatever the build's default visibility: a hidden wrapper would interpose nothing.
#pragma GCC visibility push(default)
extern "C" {

int open(const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return do_openat(AT_FDCWD, path, flags, mode, false);
}
int open64(const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return do_openat(AT_FDCWD, path, flags, mode, false);
}
int __open_2(const char* path, int flags) { return do_openat(AT_FDCWD, path, flags, 0, false); }
int __open64_2(const char* path, int flags) { return do_openat(AT_FDCWD, path, flags, 0, false); }
int openat(int dirfd, const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return do_openat(dirfd, path, flags, mode, true);
}
int openat64(int dirfd, const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return do_openat(dirfd, path, flags, mode, true);
}
int __openat_2(int dirfd, const char* path, int flags) { return do_openat(dirfd, path, flags, 0, true); }
int creat(const char* path, mode_t mode) { return do_openat(AT_FDCWD, path, O_WRONLY | O_CREAT | O_TRUNC, mode, false); }
int creat64(const char* path, mode_t mode) { return do_openat(AT_FDCWD, path, O_WRONLY | O_CREAT | O_TRUNC, mode, false); }

FILE* fopen(const char* path, const char* mode) { return do_fopen(path, mode, "fopen", __builtin_return_address(0)); }
FILE* fopen64(const char* path, const char* mode) { return do_fopen(path, mode, "fopen64", __builtin_return_address(0)); }

ssize_t write(int fd, const void* buf, size_t n) { return do_write(fd, buf, n); }
ssize_t pwrite(int fd, const void* buf, size_t n, off_t off) {
  static const auto r = real<pwrite_t>("pwrite");
  const std::string p = tracked(fd);
  if (!p.empty() && fault(kWrite, p)) return -1;  // HL_FAULT_SHORT: a plain failure here
  return r(fd, buf, n, off);
}
ssize_t pwrite64(int fd, const void* buf, size_t n, off_t off) {
  static const auto r = real<pwrite_t>("pwrite64");
  const std::string p = tracked(fd);
  if (!p.empty() && fault(kWrite, p)) return -1;
  return r(fd, buf, n, off);
}
ssize_t writev(int fd, const struct iovec* iov, int cnt) {
  static const auto r = real<writev_t>("writev");
  const std::string p = tracked(fd);
  if (!p.empty() && fault(kWrite, p)) return -1;
  return r(fd, iov, cnt);
}
ssize_t pwritev(int fd, const struct iovec* iov, int cnt, off_t off) {
  static const auto r = real<pwritev_t>("pwritev");
  const std::string p = tracked(fd);
  if (!p.empty() && fault(kWrite, p)) return -1;
  return r(fd, iov, cnt, off);
}

int fsync(int fd) {
  static const auto r = real<fd_t>("fsync");
  const std::string p = tracked(fd);
  if (!p.empty() && fault(kFsync, p)) return -1;
  return r(fd);
}
int fdatasync(int fd) {
  static const auto r = real<fd_t>("fdatasync");
  const std::string p = tracked(fd);
  if (!p.empty() && fault(kFsync, p)) return -1;
  return r(fd);
}

int close(int fd) {
  static const auto r = real<fd_t>("close");
  const std::string p = untrack(fd);
  const int rc = r(fd);
  if (rc == 0 && !p.empty() && fault(kClose, p)) return -1;  // closed all the same, as Linux does
  return rc;
}

// A plain stream's descriptor (fstream's) is closed inside glibc, where close() is not seen.
int fclose(FILE* f) {
  static const auto r = real<fclose_t>("fclose");
  const int fd = f ? fileno(f) : -1;  // -1 for the shim's own cookie streams: their close is seen
  const std::string p = fd >= 0 ? untrack(fd) : std::string();
  const int rc = r(f);
  if (rc == 0 && !p.empty() && fault(kClose, p)) return EOF;
  return rc;
}

int rename(const char* from, const char* to) {
  static const auto r = real<rename_t>("rename");
  std::string p = watched(AT_FDCWD, to);
  if (p.empty()) p = watched(AT_FDCWD, from);
  if (!p.empty() && fault(kRename, p)) return -1;
  return r(from, to);
}
int renameat(int fromfd, const char* from, int tofd, const char* to) {
  static const auto r = real<renameat_t>("renameat");
  std::string p = watched(tofd, to);
  if (p.empty()) p = watched(fromfd, from);
  if (!p.empty() && fault(kRename, p)) return -1;
  return r(fromfd, from, tofd, to);
}
int renameat2(int fromfd, const char* from, int tofd, const char* to, unsigned flags) {
  static const auto r = real<renameat2_t>("renameat2");
  std::string p = watched(tofd, to);
  if (p.empty()) p = watched(fromfd, from);
  if (!p.empty() && fault(kRename, p)) return -1;
  return r(fromfd, from, tofd, to, flags);
}

}  // extern "C"
#pragma GCC visibility pop
