#include "hybridlearn/robot/serial_port.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/robot/protocol.hpp"

namespace hybridlearn::robot {

namespace {
using Clock = std::chrono::steady_clock;
int ms_left(Clock::time_point end) {
  const auto d = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
  return d > 0 ? static_cast<int>(d) : 0;
}
}  // namespace

LineChannel::~LineChannel() { close(); }
LineChannel::LineChannel(LineChannel&& o) noexcept
    : fd_(o.fd_), name_(std::move(o.name_)), buf_(std::move(o.buf_)), dropping_(o.dropping_), error_(std::move(o.error_)) {
  o.fd_ = -1;
}
LineChannel& LineChannel::operator=(LineChannel&& o) noexcept {
  if (this != &o) {
    close();
    fd_ = o.fd_;
    name_ = std::move(o.name_);
    buf_ = std::move(o.buf_);
    dropping_ = o.dropping_;
    error_ = std::move(o.error_);
    o.fd_ = -1;
  }
  return *this;
}

void LineChannel::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool LineChannel::take_line(std::string& line, bool& too_long) {
  for (;;) {
    const std::size_t nl = buf_.find('\n');
    if (dropping_) {
      if (nl == std::string::npos) {
        buf_.clear();
        return false;
      }
      buf_.erase(0, nl + 1);
      dropping_ = false;
      too_long = true;
      line.clear();
      return true;
    }
    if (nl == std::string::npos) {
      if (buf_.size() >= kMaxLine) {  // no '\n' within a frame's length: drop to the next one
        dropping_ = true;
        continue;
      }
      return false;
    }
    if (nl + 1 > kMaxLine) {
      buf_.erase(0, nl + 1);
      too_long = true;
      line.clear();
      return true;
    }
    line.assign(buf_, 0, nl);
    buf_.erase(0, nl + 1);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    too_long = false;
    return true;
  }
}

LineChannel::Read LineChannel::read_line(int timeout_ms, std::string& line) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    bool too_long = false;
    if (take_line(line, too_long)) return too_long ? Read::too_long : Read::line;
    if (fd_ < 0) {
      error_ = "not open";
      return Read::closed;
    }
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, ms_left(end));
    if (r < 0) {
      if (errno == EINTR) continue;
      error_ = std::string("poll: ") + std::strerror(errno);
      return Read::closed;
    }
    if (r == 0) return Read::timeout;
    char chunk[256];
    const ssize_t n = ::read(fd_, chunk, sizeof chunk);
    if (n > 0) {
      buf_.append(chunk, static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    // n == 0 (end of file) or EIO (a pty whose other side closed), or POLLHUP/POLLERR.
    error_ = n == 0 ? std::string("end of file") : std::string("read: ") + std::strerror(errno);
    return Read::closed;
  }
}

bool LineChannel::write_all(std::string_view data, int timeout_ms) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (!data.empty()) {
    if (fd_ < 0) {
      error_ = "not open";
      return false;
    }
    const ssize_t n = ::write(fd_, data.data(), data.size());
    if (n > 0) {
      data.remove_prefix(static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) {
      error_ = std::string("write: ") + std::strerror(errno);
      return false;
    }
    pollfd p{fd_, POLLOUT, 0};
    const int left = ms_left(end);
    if (left == 0) {
      error_ = "write timed out (output buffer full)";
      return false;
    }
    const int r = ::poll(&p, 1, left);
    if (r > 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL))) {
      error_ = "write: the other side hung up";
      return false;
    }
  }
  return true;
}

void LineChannel::discard_input() {
  buf_.clear();
  dropping_ = false;
  if (fd_ >= 0 && ::isatty(fd_)) ::tcflush(fd_, TCIFLUSH);
}

namespace {
speed_t baud_constant(int baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    default:
      throw ValidationError("--baud", std::to_string(baud) + " is not supported (9600, 19200, 38400, 57600, 115200 or 230400)");
  }
}

void make_raw(int fd, speed_t speed, const std::string& who) {
  termios t{};
  if (::tcgetattr(fd, &t) != 0) throw ValidationError(who, std::string("is not a terminal: ") + std::strerror(errno));
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS);
  t.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  ::cfsetispeed(&t, speed);
  ::cfsetospeed(&t, speed);
  if (::tcsetattr(fd, TCSANOW, &t) != 0) throw ValidationError(who, std::string("cannot be configured: ") + std::strerror(errno));
}
}  // namespace

LineChannel open_serial(const std::string& path, int baud) {
  const speed_t speed = baud_constant(baud);
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw ValidationError("--port", "cannot open '" + path + "': " + std::strerror(errno));
  LineChannel ch(fd, path);
  make_raw(fd, speed, "--port " + path);
  ::tcflush(fd, TCIOFLUSH);  // stale bytes from before we opened it
  return ch;
}

Pty open_pty() {
  const int fd = ::posix_openpt(O_RDWR | O_NOCTTY);
  if (fd < 0) throw Error(std::string("posix_openpt: ") + std::strerror(errno));
  LineChannel ch(fd, "pty master");
  if (::grantpt(fd) != 0 || ::unlockpt(fd) != 0) throw Error(std::string("grantpt/unlockpt: ") + std::strerror(errno));
  const char* name = ::ptsname(fd);
  if (!name) throw Error(std::string("ptsname: ") + std::strerror(errno));
  std::string slave = name;
  // The line discipline sits on the slave side: make it raw before anyone opens it (no echo, no
  // CR/LF translation), and the master non-blocking.
  make_raw(fd, B57600, "pty");
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  ::fcntl(fd, F_SETFD, FD_CLOEXEC);
  return {std::move(ch), std::move(slave)};
}

}  // namespace hybridlearn::robot
