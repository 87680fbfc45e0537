#include "hybridlearn/robot/protocol.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <fcntl.h>
#include <thread>
#include <unistd.h>

#include "hybridlearn/robot/serial_port.hpp"

namespace hybridlearn::robot {
namespace {

TEST(RobotProtocol, Crc16IsCcittFalse) {
  EXPECT_EQ(crc16("123456789"), 0x29B1);  // the published check value of CRC-16/CCITT-FALSE
  EXPECT_EQ(crc16(""), 0xFFFF);
}

TEST(RobotProtocol, CommandRoundTrip) {
  for (const CommandFrame c : {CommandFrame{0, 0, 0, 0}, CommandFrame{65535, 12, -1000, 1000},
                               CommandFrame{7, 65535, -2147483647 - 1, 2147483647}}) {
    const std::string line = encode(c);
    ASSERT_EQ(line.back(), '\n');
    ASSERT_LE(line.size(), kMaxLine);
    const Decoded d = decode(line);
    ASSERT_EQ(d.kind, Decoded::Kind::command) << d.error;
    EXPECT_EQ(d.command, c);
  }
  EXPECT_EQ(encode(CommandFrame{3, 2, -500, 0}).substr(0, 13), "$C,3,2,-500,0");
}

TEST(RobotProtocol, StatusRoundTripAtTheFieldLimits) {
  const StatusFrame big{65535, 4294967295u, 65535, -2147483647 - 1, -2147483647 - 1, -2147483647 - 1, 255};
  for (const StatusFrame f : {StatusFrame{}, StatusFrame{12, 3456, 11, -785, 800, 1234, kFlagServoLimit}, big}) {
    const std::string line = encode(f);
    ASSERT_LE(line.size(), kMaxLine) << line;  // the longest possible frame fits the firmware's buffer
    const Decoded d = decode(line);
    ASSERT_EQ(d.kind, Decoded::Kind::status) << d.error;
    EXPECT_EQ(d.status, f);
  }
}

TEST(RobotProtocol, EveryFlippedBitOfTheBodyIsCaught) {
  const std::string line = encode(StatusFrame{12, 3456, 11, -785, 800, 1234, 0});
  const std::size_t star = line.find('*');
  for (std::size_t i = 1; i < star; ++i)
    for (int bit = 0; bit < 7; ++bit) {
      std::string bad = line;
      bad[i] = static_cast<char>(bad[i] ^ (1 << bit));
      if (bad[i] == '\n' || bad[i] == '*' || bad[i] == '$') continue;  // changes the framing, checked below
      const Decoded d = decode(bad);
      EXPECT_EQ(d.kind, Decoded::Kind::bad) << bad;
      EXPECT_NE(d.error.find("checksum mismatch"), std::string::npos) << bad << ": " << d.error;
    }
}

TEST(RobotProtocol, MalformedLinesSayWhy) {
  auto err = [](const std::string& s) {
    const Decoded d = decode(s);
    EXPECT_EQ(d.kind, Decoded::Kind::bad) << s;
    return d.error;
  };
  auto with_crc = [](const std::string& body) {
    char ck[8];
    std::snprintf(ck, sizeof ck, "*%04X", crc16(body));
    return "$" + body + ck;
  };
  EXPECT_NE(err("S,1,2,3*0000").find("no '$'"), std::string::npos);
  EXPECT_NE(err("$S,1,2,3").find("no '*'"), std::string::npos);
  EXPECT_NE(err("$S,1*12").find("4 hex digits"), std::string::npos);
  EXPECT_NE(err("$S,1*12G4").find("not hex"), std::string::npos);
  EXPECT_NE(err(with_crc("S,1,2,3")).find("needs 7 fields, got 3"), std::string::npos);
  EXPECT_NE(err(with_crc("C,1,2,3,4,5")).find("needs 4 fields, got 5"), std::string::npos);
  EXPECT_NE(err(with_crc("S,65536,0,0,0,0,0,0")).find("field seq = '65536'"), std::string::npos);
  EXPECT_NE(err(with_crc("S,1,-5,0,0,0,0,0")).find("field ts"), std::string::npos);
  EXPECT_NE(err(with_crc("S,1,5,0,0,,0,0")).find("field pos2 = ''"), std::string::npos);
  EXPECT_NE(err(with_crc("S,1,5,0,+3,0,0,0")).find("field pos1 = '+3'"), std::string::npos);
  EXPECT_NE(err(with_crc("S,1,5,0,3 ,0,0,0")).find("field pos1"), std::string::npos);
  EXPECT_NE(err(with_crc("C,1,2,3,2147483648")).find("field rate2"), std::string::npos);
  EXPECT_NE(err(with_crc("X,1")).find("unknown frame type 'X'"), std::string::npos);
  EXPECT_NE(err(std::string(kMaxLine + 1, 'A')).find("too long"), std::string::npos);
  // Accepted: CR LF endings, lower-case hex, and noise before the '$' (a resync).
  const std::string ok = encode(StatusFrame{5, 6, 7, 8, 9, 10, 0});
  EXPECT_EQ(decode(ok.substr(0, ok.size() - 1) + "\r\n").kind, Decoded::Kind::status);
  std::string lower = ok;
  for (std::size_t i = lower.find('*'); i < lower.size(); ++i) lower[i] = static_cast<char>(std::tolower(lower[i]));
  EXPECT_EQ(decode(lower).kind, Decoded::Kind::status);
  EXPECT_EQ(decode("\x07~" + ok).kind, Decoded::Kind::status);
}

TEST(RobotProtocol, SequenceDistanceWrapsAt65536) {
  EXPECT_EQ(seq_distance(5, 6), 1u);
  EXPECT_EQ(seq_distance(65535, 0), 1u);
  EXPECT_EQ(seq_distance(65534, 2), 4u);
  EXPECT_EQ(seq_distance(5, 5), 0u);
  EXPECT_GT(seq_distance(6, 5), kSeqModulo / 2);  // older
}

// The line channel over a real pseudo-terminal: lines, an over-long line dropped to its newline,
// a timeout, and the hang-up of the other side.
TEST(RobotSerial, LinesTimeoutsAndHangUpOnAPty) {
  Pty pty = open_pty();
  LineChannel host = open_serial(pty.slave_path, 57600);
  ASSERT_TRUE(pty.master.write_all("$one\r\n" + std::string(200, 'x') + "\n$two\n", 1000));
  std::string line;
  ASSERT_EQ(host.read_line(1000, line), LineChannel::Read::line);
  EXPECT_EQ(line, "$one");
  EXPECT_EQ(host.read_line(1000, line), LineChannel::Read::too_long);
  ASSERT_EQ(host.read_line(1000, line), LineChannel::Read::line);
  EXPECT_EQ(line, "$two");
  EXPECT_EQ(host.read_line(50, line), LineChannel::Read::timeout);
  // Host -> master: the slave is raw (no echo back to the host, no CR/LF translation).
  ASSERT_TRUE(host.write_all("$cmd\n", 1000));
  ASSERT_EQ(pty.master.read_line(1000, line), LineChannel::Read::line);
  EXPECT_EQ(line, "$cmd");
  EXPECT_EQ(host.read_line(50, line), LineChannel::Read::timeout);
  pty.master.close();
  EXPECT_EQ(host.read_line(1000, line), LineChannel::Read::closed);
  EXPECT_FALSE(host.error().empty());
}

TEST(RobotSerial, BadPortAndBaudAreNamed) {
  try {
    open_serial("/nonexistent/tty", 57600);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "--port");
  }
  Pty pty = open_pty();
  try {
    open_serial(pty.slave_path, 12345);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "--baud");
  }
}

}  // namespace
}  // namespace hybridlearn::robot
