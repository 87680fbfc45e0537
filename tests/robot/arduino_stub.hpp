#pragma once
// Just enough of the Arduino API to compile examples/scooter/firmware/scooter/scooter.ino on the
// host, so a test can check the sketch against the host's protocol codec.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace arduino_stub {
inline unsigned long now_ms = 0;
inline unsigned long echo_us = 5831;  // the HC-SR04's echo pulse (5831 us = 1000 mm)
inline std::string rx, tx;            // bytes to the sketch, bytes from it
inline int servo_us[2] = {0, 0};
}  // namespace arduino_stub

inline constexpr int LOW = 0, HIGH = 1, OUTPUT = 1, INPUT = 0;
inline unsigned long millis() { return arduino_stub::now_ms; }
inline void delayMicroseconds(unsigned int) {}
inline void digitalWrite(int, int) {}
inline void pinMode(int, int) {}
inline unsigned long pulseIn(int, int, unsigned long timeout) {
  return arduino_stub::echo_us > timeout ? 0 : arduino_stub::echo_us;
}

// The sketch's Timer1 servo code (AVR only) replaced: the pulse widths in us.
inline void servos_begin(int us) { arduino_stub::servo_us[0] = arduino_stub::servo_us[1] = us; }
inline void servo_write_us(int servo, int us) { arduino_stub::servo_us[servo] = us; }

struct SerialStub {
  void begin(long) {}
  int available() { return static_cast<int>(arduino_stub::rx.size()); }
  int read() {
    const int c = static_cast<unsigned char>(arduino_stub::rx.front());
    arduino_stub::rx.erase(0, 1);
    return c;
  }
  void write(const char* s) { arduino_stub::tx += s; }
};
inline SerialStub Serial;
