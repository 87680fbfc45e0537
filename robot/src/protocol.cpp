#include "hybridlearn/robot/protocol.hpp"

#include <cstdio>
#include <vector>

namespace hybridlearn::robot {

std::uint16_t crc16(std::string_view bytes) {
  std::uint16_t crc = 0xFFFF;
  for (unsigned char c : bytes) {
    crc ^= static_cast<std::uint16_t>(c << 8);
    for (int b = 0; b < 8; ++b) crc = (crc & 0x8000) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021) : static_cast<std::uint16_t>(crc << 1);
  }
  return crc;
}

namespace {

std::string finish(const std::string& body) {
  char tail[8];
  std::snprintf(tail, sizeof tail, "*%04X\n", crc16(body));
  return "$" + body + tail;
}

// A strict decimal integer in [lo, hi]: optional '-', 1..10 digits, nothing else.
bool parse_int(std::string_view s, long long lo, long long hi, long long& out) {
  if (s.empty()) return false;
  bool neg = false;
  std::size_t i = 0;
  if (s[0] == '-') {
    neg = true;
    i = 1;
  }
  if (i == s.size() || s.size() - i > 10) return false;
  long long v = 0;
  for (; i < s.size(); ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
    v = v * 10 + (s[i] - '0');
  }
  if (neg) v = -v;
  if (v < lo || v > hi) return false;
  out = v;
  return true;
}

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

Decoded bad(std::string why) {
  Decoded d;
  d.kind = Decoded::Kind::bad;
  d.error = std::move(why);
  return d;
}

}  // namespace

std::string encode(const CommandFrame& f) {
  char body[64];
  std::snprintf(body, sizeof body, "C,%u,%u,%d,%d", static_cast<unsigned>(f.seq % kSeqModulo),
                static_cast<unsigned>(f.ack % kSeqModulo), static_cast<int>(f.rate1), static_cast<int>(f.rate2));
  return finish(body);
}

std::string encode(const StatusFrame& f) {
  char body[96];
  std::snprintf(body, sizeof body, "S,%u,%u,%u,%d,%d,%d,%d", static_cast<unsigned>(f.seq % kSeqModulo),
                static_cast<unsigned>(f.ts), static_cast<unsigned>(f.cmd % kSeqModulo), static_cast<int>(f.pos1),
                static_cast<int>(f.pos2), static_cast<int>(f.dist), static_cast<int>(f.flags));
  return finish(body);
}

Decoded decode(std::string_view line) {
  if (line.size() > kMaxLine) return bad("too long (" + std::to_string(line.size()) + " bytes, at most " + std::to_string(kMaxLine) + ")");
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
  const std::size_t dollar = line.rfind('$');  // a line may start with noise left from a resync
  if (dollar == std::string_view::npos) return bad("malformed: no '$'");
  line.remove_prefix(dollar + 1);
  const std::size_t star = line.find('*');
  if (star == std::string_view::npos) return bad("malformed: no '*' before the checksum");
  const std::string_view body = line.substr(0, star), ck = line.substr(star + 1);
  if (ck.size() != 4) return bad("malformed: checksum must be 4 hex digits, got '" + std::string(ck) + "'");
  unsigned want = 0;
  for (char c : ck) {
    const int h = hex_digit(c);
    if (h < 0) return bad("malformed: checksum '" + std::string(ck) + "' is not hex");
    want = want * 16 + static_cast<unsigned>(h);
  }
  const unsigned got = crc16(body);
  if (got != want) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "checksum mismatch (frame says %04X, bytes give %04X)", want, got);
    return bad(buf);
  }
  std::vector<std::string_view> f;
  for (std::size_t p = 0;;) {
    const std::size_t c = body.find(',', p);
    f.push_back(body.substr(p, c == std::string_view::npos ? std::string_view::npos : c - p));
    if (c == std::string_view::npos) break;
    p = c + 1;
  }
  constexpr long long i32lo = -2147483648LL, i32hi = 2147483647LL, seqhi = kSeqModulo - 1;
  long long v[8] = {};
  auto fields = [&](std::size_t n, const long long* lo, const long long* hi, const char* const* names) -> std::string {
    if (f.size() != n + 1)
      return "malformed: '" + std::string(f[0]) + "' frame needs " + std::to_string(n) + " fields, got " + std::to_string(f.size() - 1);
    for (std::size_t i = 0; i < n; ++i)
      if (!parse_int(f[i + 1], lo[i], hi[i], v[i]))
        return "malformed: field " + std::string(names[i]) + " = '" + std::string(f[i + 1]) + "' is not an integer in [" +
               std::to_string(lo[i]) + ", " + std::to_string(hi[i]) + "]";
    return {};
  };
  Decoded d;
  if (f[0] == "C") {
    static const long long lo[] = {0, 0, i32lo, i32lo}, hi[] = {seqhi, seqhi, i32hi, i32hi};
    static const char* const names[] = {"seq", "ack", "rate1", "rate2"};
    if (auto e = fields(4, lo, hi, names); !e.empty()) return bad(e);
    d.kind = Decoded::Kind::command;
    d.command = {static_cast<std::uint32_t>(v[0]), static_cast<std::uint32_t>(v[1]), static_cast<std::int32_t>(v[2]),
                 static_cast<std::int32_t>(v[3])};
    return d;
  }
  if (f[0] == "S") {
    static const long long lo[] = {0, 0, 0, i32lo, i32lo, i32lo, 0}, hi[] = {seqhi, 4294967295LL, seqhi, i32hi, i32hi, i32hi, 255};
    static const char* const names[] = {"seq", "ts", "cmd", "pos1", "pos2", "dist", "flags"};
    if (auto e = fields(7, lo, hi, names); !e.empty()) return bad(e);
    d.kind = Decoded::Kind::status;
    d.status = {static_cast<std::uint32_t>(v[0]), static_cast<std::uint32_t>(v[1]), static_cast<std::uint32_t>(v[2]),
                static_cast<std::int32_t>(v[3]),  static_cast<std::int32_t>(v[4]),  static_cast<std::int32_t>(v[5]),
                static_cast<std::int32_t>(v[6])};
    return d;
  }
  return bad("malformed: unknown frame type '" + std::string(f[0]) + "'");
}

}  // namespace hybridlearn::robot
