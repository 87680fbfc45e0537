#pragma once
// A line-oriented, never-blocking-forever byte channel over a POSIX file descriptor: a serial
// device opened with termios (raw 8N1, the chosen baud rate), or either side of a pseudo-terminal
// (the emulator's master, a test's slave). Every wait is a poll() with a timeout.
#include <cstdint>
#include <string>
#include <string_view>

namespace hybridlearn::robot {

class LineChannel {
 public:
  LineChannel() = default;
  explicit LineChannel(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  ~LineChannel();
  LineChannel(LineChannel&& o) noexcept;
  LineChannel& operator=(LineChannel&& o) noexcept;
  LineChannel(const LineChannel&) = delete;
  LineChannel& operator=(const LineChannel&) = delete;

  int fd() const noexcept { return fd_; }
  const std::string& name() const noexcept { return name_; }
  bool is_open() const noexcept { return fd_ >= 0; }
  void close();

  enum class Read {
    line,      // `line` holds one line (its '\n' stripped)
    too_long,  // more than kMaxLine bytes without '\n': dropped up to the next '\n'
    timeout,   // nothing complete within the timeout
    closed,    // end of file, hang-up or I/O error (the other side is gone); `error` says which
  };
  // Waits at most timeout_ms (>= 0) for one complete line.
  Read read_line(int timeout_ms, std::string& line);
  // Writes all of `data` within timeout_ms; false (and `error`) when the link is gone or stuck.
  bool write_all(std::string_view data, int timeout_ms);
  // Drops everything received but not yet read (also in the kernel's buffer).
  void discard_input();
  const std::string& error() const noexcept { return error_; }

 private:
  bool take_line(std::string& line, bool& too_long);
  int fd_ = -1;
  std::string name_;
  std::string buf_;
  bool dropping_ = false;  // inside an over-long line: discard up to its '\n'
  std::string error_;
};

// Opens a serial device (or a pty slave) read/write, raw 8N1, no flow control, at `baud`
// (9600 ... 230400). Throws ValidationError("--port" / "--baud", ...) when it cannot.
LineChannel open_serial(const std::string& path, int baud);

// A new pseudo-terminal: the master side (raw mode) and the slave's path (/dev/pts/N).
struct Pty {
  LineChannel master;
  std::string slave_path;
};
Pty open_pty();

}  // namespace hybridlearn::robot
