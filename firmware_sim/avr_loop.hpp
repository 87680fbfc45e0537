#pragma once
// Firmware in the loop: the scooter's real firmware (its ELF for the ATmega328P) on simavr's
// simulated chip, wired to a simulated robot (docs/robot-protocol.md, "Firmware in the loop"):
//  * UART0 <-> a byte channel (the master side of a pty that `hybridlearn robot` opens), through a
//    model of the serial line: each byte takes 10 bit times of the sender's baud rate, and the
//    receiver samples it at its own baud rate (the chip's: UBRR0 and U2X0 as the firmware set them);
//  * Timer1's compare outputs on PB1/PB2 (pins 9, 10) -> pulse widths -> servo targets; two servos
//    follow them at up to servo_speed and move the same plant `robot-emulator --plant` uses;
//  * the HC-SR04: a trigger pulse on PD7 (pin 7) is answered on PB0 (pin 8) by an echo as long
//    as the sound takes to the wall and back.
// Everything runs in simulated time (avr->cycle at 16 MHz); in lockstep the simulation waits (in
// wall time) for the host's reply to each status frame, so a host that is slower than the
// simulation does not look silent to the firmware's watchdog.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hybridlearn/robot/serial_port.hpp"

namespace hybridlearn::firmware_sim {

struct SimOptions {
  std::string elf;                 // the firmware (scripts/build-firmware's scooter.elf)
  std::string plant = "scooter";   // robot-emulator's --plant
  double servo_limit = 0.8;        // rad about each servo's centre where the servo stops (as the emulator)
  double servo_speed = 5.0;        // rad/s: the fastest a servo follows its pulse
  double us_centre = 1500.0;       // the servos' calibration: pulse width at the centre ...
  double us_per_rad = 318.0;       // ... and per radian (the firmware's US_CENTRE, US_PER_RAD)
  double distance_origin = 1.0;    // m from the sensor to the wall when the plant's x_E is 0
  double sound_speed = 343.0;      // m/s
  double echo_delay_us = 450.0;    // the HC-SR04's delay from the trigger's end to the echo's start
  double sensor_range = 4.0;       // m: no echo beyond (or closer than 0.02 m)
  long no_echo_after = 0;          // fault: no echo after N status frames (0: never)
  double host_baud = 57600.0;      // the host side of the line (its UART's real rate)
  double reply_delay_ms = 1.0;     // simulated time from a status frame's last byte to the reply's first
  int lockstep_timeout_ms = 1000;  // wall time to wait for a reply to each status frame (0: no lockstep)
  // Hold the host's bytes until the chip's next HC-SR04 trigger, so they arrive while the firmware
  // blocks in pulseIn: the worst case for its 64-byte receive buffer (tests).
  bool reply_at_trigger = false;
  long corrupt_every = 0;          // fault: one flipped bit in every N-th frame, each direction (0: never)
  double max_sim_time = 0.0;       // s of simulated time, then stop (0: until the host disconnects)
  int connect_timeout_ms = 30000;  // no host within this long (wall): give up
};

// A change of a servo's pulse width (only changes are logged).
struct PulseChange {
  double t;       // s, simulated: the end of the first pulse with the new width
  int servo;      // 0: pin 9, 1: pin 10
  double width_us;
};
// A line from the host as it reached the chip (after the line model and any injected fault).
struct CommandDelivery {
  long seq;       // the seq of the command the host sent (-1: the host's line was not a command)
  double t_done;  // s, simulated: its '\n' reached the chip
  bool corrupted; // a bit was flipped on purpose on the way (corrupt_every)
};
// A status frame as the host received it, and the trigger that measured its distance.
struct StatusSeen {
  double t_trigger;  // s, simulated: the HC-SR04's trigger pulse ended
  double t_sent;     // s, simulated: the chip wrote its '\n' to the UART
  double true_mm;    // the plant's distance at the trigger (-1: no echo given)
  bool decoded;      // the line decoded as a status frame (false: corrupted on purpose, or garbled)
  long cmd;          // its cmd field
  long dist_mm;      // its dist field
  int flags;
};

struct SimStats {
  long frames = 0, commands = 0, frames_corrupted = 0, commands_corrupted = 0;
  long line_errors = 0;          // bytes the line model changed or framed wrongly (baud mismatch)
  long flow_stalls = 0;          // byte times the line waited for simavr's receive FIFO (XOFF)
  double sim_time = 0.0, wall_time = 0.0;  // s
  int ubrr = 0;                  // UBRR0 and U2X0 as the firmware left them
  bool u2x = false;
  double chip_baud = 0.0;        // F_CPU / ((U2X0 ? 8 : 16) (UBRR0 + 1))
  long pulse_count[2] = {0, 0};  // servo pulses seen on pins 9 and 10 (50 Hz)
  // Pulses whose fall on the pin came more than 1 us from OCR1x's compare time (simavr 1.6 does not
  // retime the compare after an OCR1x write in fast PWM; the widths are taken from OCR1x).
  long pulse_pin_mismatch[2] = {0, 0};
  std::vector<PulseChange> pulses;
  std::vector<CommandDelivery> deliveries;
  std::vector<StatusSeen> status;
  double final_distance = 0.0;   // m, the plant's x_E at the end
  std::string end;               // why serve() returned
};

// Decodes one byte sent at sender_baud as a receiver at receiver_baud samples it (each bit in
// its middle, from the start bit's falling edge; the line after the stop bit is taken as the next
// start bit, the worst case of back-to-back bytes). framing_error: the stop bit sampled as 0.
std::uint8_t resample_byte(std::uint8_t byte, double sender_baud, double receiver_baud, bool& framing_error);

class FirmwareSim {
 public:
  explicit FirmwareSim(SimOptions options);  // loads the ELF and the plant; throws ValidationError
  ~FirmwareSim();
  FirmwareSim(const FirmwareSim&) = delete;
  FirmwareSim& operator=(const FirmwareSim&) = delete;
  // Runs the firmware for one host on `port` until the host disconnects, max_sim_time, or `stop`.
  SimStats serve(robot::LineChannel& port, const std::atomic<bool>* stop = nullptr);
  // The best hand-designed gait of the plant (scooter only; m/s of reward rate), forward / backward.
  double hand_gait_rate(int direction) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hybridlearn::firmware_sim
