#pragma once
// The host <-> robot serial protocol of docs/robot-protocol.md: ASCII lines
//   $<type>,<seq>,<field>,...*<CRC>\n
// with <CRC> the CRC-16/CCITT-FALSE of the bytes between '$' and '*' as 4 upper-case hex digits.
// Integer fields only, so the Arduino side parses them with strtol and no floating point.
//   C (host -> robot): seq, ack (seq of the status frame this answers), rate1, rate2   [mrad/s]
//   S (robot -> host): seq, ts [ms, robot clock], cmd (seq of the command in effect),
//                      pos1, pos2 [mrad], dist [mm], flags (bit 0: no echo; bit 1: servo limit)
// Sequence numbers count modulo 65536 on each side.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn::robot {

inline constexpr std::size_t kMaxLine = 80;  // bytes of one frame, '\n' included
inline constexpr std::uint32_t kSeqModulo = 65536;
inline constexpr int kFlagNoEcho = 1;        // the distance sensor got no echo: dist is meaningless
inline constexpr int kFlagServoLimit = 2;    // a servo was stopped at its limit (informative)

// A link failure the host cannot recover from (silent robot, hang-up, too many bad frames).
class LinkError : public Error {
 public:
  using Error::Error;
};

struct CommandFrame {
  std::uint32_t seq = 0;
  std::uint32_t ack = 0;
  std::int32_t rate1 = 0, rate2 = 0;  // mrad/s
  bool operator==(const CommandFrame&) const = default;
};

struct StatusFrame {
  std::uint32_t seq = 0;
  std::uint32_t ts = 0;    // ms since the robot started (wraps after 49 days)
  std::uint32_t cmd = 0;   // seq of the last command the robot applied
  std::int32_t pos1 = 0, pos2 = 0;  // mrad
  std::int32_t dist = 0;   // mm
  std::int32_t flags = 0;
  bool operator==(const StatusFrame&) const = default;
};

std::uint16_t crc16(std::string_view bytes);  // CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF)

// Encodes a frame into one line ending in '\n'.
std::string encode(const CommandFrame& f);
std::string encode(const StatusFrame& f);

// The outcome of decoding one line (without or with its trailing "\r\n" / "\n").
struct Decoded {
  enum class Kind { command, status, bad } kind = Kind::bad;
  CommandFrame command;
  StatusFrame status;
  std::string error;  // why a line is bad: "checksum mismatch (...)", "malformed: ...", "too long"
};
Decoded decode(std::string_view line);

// Frames between two sequence numbers a -> b modulo 65536 (1 = the next one, 0 = a repeat;
// values above 32768 mean b is older than a).
inline std::uint32_t seq_distance(std::uint32_t a, std::uint32_t b) { return (b + kSeqModulo - a) % kSeqModulo; }

}  // namespace hybridlearn::robot
