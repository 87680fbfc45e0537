// Robot side of docs/robot-protocol.md for the paper's two-servo "scooter" (Section IV-D):
// Arduino (Uno/Nano), two hobby servos, an HC-SR04 ultrasonic sensor, a serial link (USB or an
// XBee in transparent mode on the hardware UART) at 57600 baud.
//
//   host -> robot  $C,<seq>,<ack>,<rate1>,<rate2>*<CRC>\n          rates in mrad/s
//   robot -> host  $S,<seq>,<ts>,<cmd>,<pos1>,<pos2>,<dist>,<flags>*<CRC>\n
//                  ts ms since boot, pos in mrad (0 = servo centre), dist in mm,
//                  flags bit 0 = no echo (dist meaningless), bit 1 = a servo at its limit
//   <CRC>: CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) of the bytes between '$' and '*',
//          4 upper-case hex digits.
//
// Every 50 ms the sketch integrates the last commanded rates into the servo targets (clamped to
// the limits), writes them to the servos, measures the distance and sends one status frame. A
// hobby servo reports no angle, so pos is the commanded target (the servo follows it at up to
// ~5 rad/s, far faster than the learner's 1 rad/s). Watchdog: no valid command for 500 ms (host
// gone, link down) -> rates 0, the servos hold still. Integer arithmetic only.
//
// Build and flash: scripts/build-firmware (docs/robot-protocol.md). The servos are driven by
// Timer1 directly (no Servo library); the host-side test (tests/robot/firmware_test.cpp) supplies
// servos_begin() and servo_write_us() in place of the Timer1 code below.
#if defined(__AVR__)
#include <avr/sleep.h>
#endif

const long BAUD = 57600;
const int SERVO1_PIN = 9, SERVO2_PIN = 10, TRIG_PIN = 7, ECHO_PIN = 8;
const long PERIOD_MS = 50;          // status frame period (20 Hz)
const long WATCHDOG_MS = 500;
const long LIMIT_MRAD = 800;        // servo range +-0.8 rad about the centre (host: --servo-min/max)
const long US_CENTRE = 1500;        // pulse width at the servo's centre
const long US_PER_RAD = 318;        // 1000 us per 180 degrees = 318.3 us/rad (adjust per servo)
const unsigned long ECHO_TIMEOUT_US = 25000;  // ~4.3 m; no echo within it -> flag bit 0
const int MAX_LINE = 80;            // the protocol's longest frame, '\n' included

long pos1_urad = 0, pos2_urad = 0;  // targets in micro-radians (fine enough to integrate 1 mrad/s at 20 Hz)
long rate1 = 0, rate2 = 0;          // mrad/s
unsigned int status_seq = 0, cmd_seq = 0;
unsigned long last_cmd_ms = 0, next_ms = 0;
char line[MAX_LINE + 1];
int line_len = 0;
bool dropping = false;              // inside an over-long line: skip to its '\n'

unsigned int crc16(const char* p, int n) {
  unsigned int crc = 0xFFFF;
  for (int i = 0; i < n; ++i) {
    crc ^= (unsigned int)(unsigned char)p[i] << 8;
    for (int b = 0; b < 8; ++b) crc = (crc & 0x8000) ? (crc << 1) ^ 0x1021 : crc << 1;
  }
  return crc & 0xFFFF;
}

int hexval(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// Parses a strict decimal integer field ending at ',' or '*'; returns the next position or 0.
const char* field(const char* p, long* out) {
  char* end;
  if (*p != '-' && (*p < '0' || *p > '9')) return 0;
  *out = strtol(p, &end, 10);
  if (end == p || (*end != ',' && *end != '*')) return 0;
  return *end == ',' ? end + 1 : end;
}

// A complete line: check the frame, apply a valid command. Bad lines are ignored (the host
// notices from the status frames' cmd field and its own timeouts).
void handle_line(char* s, int n) {
  while (n > 0 && (s[n - 1] == '\r')) --n;
  s[n] = 0;
  char* dollar = strrchr(s, '$');
  if (!dollar) return;
  char* star = strchr(dollar, '*');
  if (!star || strlen(star) != 5) return;
  unsigned int want = 0;
  for (int i = 1; i <= 4; ++i) {
    int h = hexval(star[i]);
    if (h < 0) return;
    want = want * 16 + h;
  }
  if (crc16(dollar + 1, star - dollar - 1) != want) return;
  if (dollar[1] != 'C' || dollar[2] != ',') return;
  long seq, ack, r1, r2;
  const char* p = dollar + 3;
  if (!(p = field(p, &seq)) || !(p = field(p, &ack)) || !(p = field(p, &r1)) || !(p = field(p, &r2)) || *p != '*') return;
  if (seq < 0 || seq > 65535) return;
  cmd_seq = (unsigned int)seq;
  rate1 = r1;
  rate2 = r2;
  last_cmd_ms = millis();
}

void read_serial() {
  while (Serial.available() > 0) {
    char c = (char)Serial.read();
    if (c == '\n') {
      if (!dropping) handle_line(line, line_len);
      line_len = 0;
      dropping = false;
    } else if (!dropping) {
      if (line_len >= MAX_LINE - 1) dropping = true;  // too long for any frame
      else line[line_len++] = c;
    }
  }
}

long clamp_urad(long v, bool* hit) {
  if (v > LIMIT_MRAD * 1000) { *hit = true; return LIMIT_MRAD * 1000; }
  if (v < -LIMIT_MRAD * 1000) { *hit = true; return -LIMIT_MRAD * 1000; }
  return v;
}

#if defined(__AVR__)
// Servos on Timer1: pin 9 = OC1A (PB1), pin 10 = OC1B (PB2). Fast PWM mode 14 (TOP = ICR1),
// clk/8 = 0.5 us per tick, ICR1 = 39999: a 20 ms (50 Hz) period; the pin is set at BOTTOM and
// cleared at OCR1x, so OCR1x = 2 x the pulse width in us. OCR1x are double-buffered in this mode
// (a write takes effect at the next period), so a pulse is never cut short.
void servos_begin(int us) {
  TCCR1B = 0;  // stop the timer (init() left it in 8-bit phase-correct PWM)
  TCCR1A = 0;  // normal mode: OCR1x are written directly, so the first pulse has the right width
  TCNT1 = 0;
  OCR1A = OCR1B = 2 * us;
  TCCR1A = _BV(COM1A1) | _BV(COM1B1) | _BV(WGM11);  // non-inverting on both, WGM 14 ...
  TCCR1B = _BV(WGM13) | _BV(WGM12);                 // ... (ICR1 is writable only in a mode that uses it)
  ICR1 = 39999;
  TCCR1B |= _BV(CS11);  // start, clk/8
  pinMode(SERVO1_PIN, OUTPUT);
  pinMode(SERVO2_PIN, OUTPUT);
}

void servo_write_us(int servo, int us) {
  if (servo == 0) OCR1A = 2 * us;
  else OCR1B = 2 * us;
}
#endif

void write_servo(int servo, long urad) { servo_write_us(servo, (int)(US_CENTRE + urad / 1000 * US_PER_RAD / 1000)); }

long distance_mm(bool* no_echo) {
  digitalWrite(TRIG_PIN, LOW);
  delayMicroseconds(2);
  digitalWrite(TRIG_PIN, HIGH);
  delayMicroseconds(10);
  digitalWrite(TRIG_PIN, LOW);
  unsigned long us = pulseIn(ECHO_PIN, HIGH, ECHO_TIMEOUT_US);
  if (us == 0) { *no_echo = true; return 0; }
  return (long)(us * 343UL / 2000UL);  // 343 m/s, there and back
}

// Nothing to do before the next interrupt (Timer0's millis() tick every 1.024 ms, or a received
// byte): idle sleep, in which the timers and the UART keep running. A byte that arrives between
// read_serial() and the sleep waits in the receive buffer for at most one tick.
void idle() {
#if defined(__AVR__)
  set_sleep_mode(SLEEP_MODE_IDLE);
  sleep_mode();
#endif
}

void setup() {
  Serial.begin(BAUD);
#if defined(__AVR__) && F_CPU == 16000000L
  // The core sets 57600 at 16 MHz without U2X (UBRR0 = 16: 58824 baud, +2.1 %, past the
  // datasheet's recommended +-2.0 % for the receiver). Double speed, UBRR0 = 34: 57143 baud,
  // -0.8 % (and exactly the Uno's USB bridge, an ATmega16U2 at 16 MHz with U2X).
  UCSR0A |= _BV(U2X0);
  UBRR0 = 34;
#endif
  pinMode(TRIG_PIN, OUTPUT);
  pinMode(ECHO_PIN, INPUT);
  servos_begin((int)US_CENTRE);  // start at the centre: inside every decision boundary
  next_ms = millis() + PERIOD_MS;
}

void loop() {
  read_serial();
  unsigned long now = millis();
  if ((long)(now - next_ms) < 0) {
    idle();
    return;
  }
  next_ms += PERIOD_MS;
  if (now - last_cmd_ms > WATCHDOG_MS) rate1 = rate2 = 0;
  bool at_limit = false, no_echo = false;
  // mrad/s * ms = urad
  pos1_urad = clamp_urad(pos1_urad + rate1 * PERIOD_MS, &at_limit);
  pos2_urad = clamp_urad(pos2_urad + rate2 * PERIOD_MS, &at_limit);
  write_servo(0, pos1_urad);
  write_servo(1, pos2_urad);
  long dist = distance_mm(&no_echo);
  int flags = (no_echo ? 1 : 0) | (at_limit ? 2 : 0);
  char body[72];
  snprintf(body, sizeof body, "S,%u,%lu,%u,%ld,%ld,%ld,%d", status_seq, (unsigned long)now, cmd_seq, pos1_urad / 1000,
           pos2_urad / 1000, dist, flags);
  char frame[MAX_LINE + 1];
  snprintf(frame, sizeof frame, "$%s*%04X\n", body, crc16(body, strlen(body)));
  Serial.write(frame);
  status_seq = (status_seq + 1) & 0xFFFF;
  read_serial();
}
