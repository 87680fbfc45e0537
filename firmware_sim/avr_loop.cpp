#include "avr_loop.hpp"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <thread>

#include <Eigen/Dense>

#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_cycle_timers.h>
#include <sim_elf.h>
#include <sim_irq.h>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/robot/emulator.hpp"
#include "hybridlearn/robot/protocol.hpp"
#include "hybridlearn/systems/scooter.hpp"

namespace hybridlearn::firmware_sim {
namespace {
constexpr double kFcpu = 16e6;                   // the Uno's crystal
constexpr avr_cycle_count_t kPlantTick = 16000;  // 1 ms: the plant's (and the host poll's) step
// ATmega328P data-space addresses (datasheet, register summary).
constexpr int kUCSR0A = 0xC0, kUBRR0L = 0xC4, kUBRR0H = 0xC5, kU2X0 = 1;
constexpr int kTCCR1B = 0x81, kOCR1AL = 0x88, kOCR1BL = 0x8A;
using Clock = std::chrono::steady_clock;
}  // namespace

std::uint8_t resample_byte(std::uint8_t byte, double sender_baud, double receiver_baud, bool& framing_error) {
  auto sent_bit = [&](int j) -> int {
    if (j <= 0) return 0;                       // start bit
    if (j <= 8) return (byte >> (j - 1)) & 1;   // data, LSB first
    if (j == 9) return 1;                       // stop bit
    return 0;                                   // the next byte's start bit
  };
  // The receiver samples its bit k at (k + 1/2) of its bit times after the start edge.
  const double ratio = sender_baud / receiver_baud;
  auto sample = [&](int k) { return sent_bit(static_cast<int>(std::floor((k + 0.5) * ratio))); };
  std::uint8_t out = 0;
  for (int k = 1; k <= 8; ++k) out = static_cast<std::uint8_t>(out | (sample(k) << (k - 1)));
  framing_error = sample(9) == 0;
  return out;
}

struct FirmwareSim::Impl {
  SimOptions o;
  robot::EmulatedPlant ep;
  std::unique_ptr<robot::ServoPlant> plant;
  avr_t* avr = nullptr;
  avr_irq_t* uart_in = nullptr;
  avr_irq_t* echo_pin = nullptr;
  avr_uart_t* uart = nullptr;
  bool xoff = false;  // simavr's receive FIFO is full: hold the line
  robot::LineChannel* port = nullptr;
  SimStats st;
  std::string end;  // set by a callback: stop

  // Servos: the last rising edge and width of each pulse train.
  avr_cycle_count_t rise[2] = {0, 0};
  double latched[2] = {0.0, 0.0};  // us: the width of the pulse in progress (OCR1x at BOTTOM)
  double width[2] = {0.0, 0.0};    // us: of the last whole pulse; 0: no pulse yet (the servo holds)
  // HC-SR04.
  avr_cycle_count_t trig_rise = 0;
  double echo_cycles = 0.0;
  bool echo_high = false;
  double next_true_mm = -1.0, next_trigger_t = 0.0;
  // The line, chip -> host and host -> chip.
  std::string out_line, host_buf;
  std::deque<std::uint8_t> to_chip;
  struct LineMeta {
    long seq;        // the host's command seq (-1: not a command)
    bool corrupted;  // a bit flipped on purpose
  };
  std::deque<LineMeta> line_meta;  // per host line queued, popped at its '\n'
  bool feeding = false;
  bool held = false;  // reply_at_trigger: bytes wait for the next trigger
  double next_byte_at = 0.0;        // cycles (fractional: a byte is 2777.8 cycles at 57600 baud)
  long host_lines = 0, lines_before_reply = 0;
  bool awaiting_reply = false;

  ~Impl() {
    if (avr) {
      avr_terminate(avr);
      std::free(avr);  // avr_make_mcu_by_name's allocation (avr_terminate frees what it holds)
    }
  }
  double now() const { return static_cast<double>(avr->cycle) / kFcpu; }
  double byte_cycles() const { return 10.0 * kFcpu / o.host_baud; }

  void load();
  void wire();
  void on_servo_pin(int j, std::uint32_t level);
  void on_trigger(std::uint32_t level);
  void on_uart_out(std::uint8_t b);
  void status_line_done();
  void queue_host_bytes(const char* p, std::size_t n);
  void start_feeding(bool at_trigger = false);
  avr_cycle_count_t feed_next(avr_cycle_count_t when);
  void plant_tick();
  bool poll_host(int timeout_ms);
  void chip_baud();
};

void FirmwareSim::Impl::load() {
  // elf_read_firmware's buffers, freed however load() ends (avr_load_firmware copies them).
  struct Firmware {
    elf_firmware_t fw{};
    ~Firmware() {
      std::free(fw.flash);
      std::free(fw.eeprom);
      std::free(fw.fuse);
      std::free(fw.lockbits);
#if ELF_SYMBOLS
      for (std::uint32_t i = 0; i < fw.symbolcount; ++i) std::free(fw.symbol[i]);
      std::free(fw.symbol);
#endif
    }
  } elf;
  elf_firmware_t& fw = elf.fw;
  if (elf_read_firmware(o.elf.c_str(), &fw) != 0)
    throw ValidationError("--elf", "cannot read '" + o.elf + "' as an AVR ELF file");
  avr = avr_make_mcu_by_name("atmega328p");
  if (!avr) throw Error("simavr has no atmega328p");
  if (avr_init(avr) != 0) throw Error("simavr: avr_init failed");
  avr->frequency = static_cast<std::uint32_t>(kFcpu);
  avr_load_firmware(avr, &fw);
  // No real-time pacing: a sleeping chip jumps to its next event (simavr would usleep), and no
  // usleep when the firmware polls UCSR0A, nor console echo of the UART.
  avr->sleep = [](avr_t*, avr_cycle_count_t) {};
  std::uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~static_cast<std::uint32_t>(AVR_UART_FLAG_POLL_SLEEP | AVR_UART_FLAG_STDIO);
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
}

void FirmwareSim::Impl::wire() {
  auto* self = this;
  for (avr_io_t* io = avr->io_port; io; io = io->next)
    if (std::strcmp(io->kind, "uart") == 0 && reinterpret_cast<avr_uart_t*>(io)->name == '0')
      uart = reinterpret_cast<avr_uart_t*>(io);  // avr_uart_t begins with its avr_io_t
  if (!uart) throw Error("simavr: the atmega328p has no UART0");
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          [](avr_irq_t*, std::uint32_t, void* p) { static_cast<Impl*>(p)->xoff = true; }, self);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          [](avr_irq_t*, std::uint32_t, void* p) { static_cast<Impl*>(p)->xoff = false; }, self);
  uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          [](avr_irq_t*, std::uint32_t v, void* p) {
                            static_cast<Impl*>(p)->on_uart_out(static_cast<std::uint8_t>(v));
                          },
                          self);
  // Pins 9 and 10 = PB1, PB2 (OC1A, OC1B); trigger pin 7 = PD7; echo pin 8 = PB0.
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 1),
                          [](avr_irq_t*, std::uint32_t v, void* p) { static_cast<Impl*>(p)->on_servo_pin(0, v); }, self);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 2),
                          [](avr_irq_t*, std::uint32_t v, void* p) { static_cast<Impl*>(p)->on_servo_pin(1, v); }, self);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 7),
                          [](avr_irq_t*, std::uint32_t v, void* p) { static_cast<Impl*>(p)->on_trigger(v); }, self);
  echo_pin = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 0);
  avr_raise_irq(echo_pin, 0);
  avr_cycle_timer_register(
      avr, kPlantTick,
      [](avr_t*, avr_cycle_count_t when, void* p) -> avr_cycle_count_t {
        static_cast<Impl*>(p)->plant_tick();
        return when + kPlantTick;
      },
      self);
}

void FirmwareSim::Impl::on_servo_pin(int j, std::uint32_t level) {
  // Fast PWM: the pin rises at BOTTOM, where the chip loads OCR1x from its buffer, and falls at
  // the compare match. simavr 1.6 keeps the compare time it computed when the timer started (an
  // OCR1x write in this mode does not retime it), so the width is taken from OCR1x as latched at
  // the rising edge; the pin's own fall is compared with it and mismatches are counted.
  const auto J = static_cast<std::size_t>(j);
  if (level & 1) {
    rise[J] = avr->cycle;
    const int lo = j == 0 ? kOCR1AL : kOCR1BL;
    const int ocr = avr->data[lo] | (avr->data[lo + 1] << 8);
    static constexpr int kPrescale[8] = {0, 1, 8, 64, 256, 1024, 0, 0};
    latched[J] = (ocr + 1) * kPrescale[avr->data[kTCCR1B] & 7] * 1e6 / kFcpu;
    return;
  }
  const double pin_w = static_cast<double>(avr->cycle - rise[J]) * 1e6 / kFcpu;
  if (latched[J] < 400.0 || latched[J] > 2600.0) return;  // not a servo pulse (the timer being set up)
  ++st.pulse_count[J];
  if (std::abs(pin_w - latched[J]) > 1.0) ++st.pulse_pin_mismatch[J];
  if (std::abs(latched[J] - width[J]) >= 0.25) st.pulses.push_back({now(), j, latched[J]});  // changes only
  width[J] = latched[J];
}

void FirmwareSim::Impl::plant_tick() {
  // Each servo moves toward the angle its pulse commands (within its range) at up to servo_speed.
  const double h = static_cast<double>(kPlantTick) / kFcpu;
  Eigen::Vector2d u = Eigen::Vector2d::Zero();
  for (int j = 0; j < 2; ++j) {
    const auto J = static_cast<std::size_t>(j);
    if (width[J] == 0.0) continue;
    const double target = std::clamp((width[J] - o.us_centre) / o.us_per_rad, plant->min_angle(j), plant->max_angle(j));
    u[j] = std::clamp((target - plant->angle(j)) / h, -o.servo_speed, o.servo_speed);
  }
  plant->step(u, h);
}

void FirmwareSim::Impl::on_trigger(std::uint32_t level) {
  if (level & 1) {
    trig_rise = avr->cycle;
    return;
  }
  if (static_cast<double>(avr->cycle - trig_rise) < 8e-6 * kFcpu) return;  // the HC-SR04 needs >= 10 us
  next_trigger_t = now();
  if (held) start_feeding(true);
  const double d = o.distance_origin + plant->distance();
  const bool fault = o.no_echo_after && st.frames >= o.no_echo_after;
  if (fault || echo_high || d < 0.02 || d > o.sensor_range) {
    next_true_mm = -1.0;  // no echo: pulseIn times out
    return;
  }
  next_true_mm = d * 1000.0;
  echo_cycles = 2.0 * d / o.sound_speed * kFcpu;
  avr_cycle_timer_register(
      avr, static_cast<avr_cycle_count_t>(o.echo_delay_us * 1e-6 * kFcpu),
      [](avr_t*, avr_cycle_count_t when, void* p) -> avr_cycle_count_t {
        Impl& s = *static_cast<Impl*>(p);
        s.echo_high = !s.echo_high;
        avr_raise_irq(s.echo_pin, s.echo_high ? 1 : 0);
        return s.echo_high ? when + static_cast<avr_cycle_count_t>(std::llround(s.echo_cycles)) : 0;
      },
      this);
}

void FirmwareSim::Impl::chip_baud() {
  st.ubrr = avr->data[kUBRR0L] | ((avr->data[kUBRR0H] & 0x0F) << 8);
  st.u2x = (avr->data[kUCSR0A] >> kU2X0) & 1;
  st.chip_baud = kFcpu / ((st.u2x ? 8.0 : 16.0) * (st.ubrr + 1));
  // simavr paces its receiver at one byte per cycles_per_byte, which 1.6 computes as start + data
  // + a parity bit + stop, parity or not (11 bits for 8N1). A real receiver resynchronises on
  // each start bit, so it takes bytes at the sender's pace (whether it decodes them at its own
  // rate is the line model's question, resample_byte). So the byte time is the line's: 10 bits at
  // the host's rate (which also times the chip's transmitter: 0.8 % fast at 57143 baud).
  uart->cycles_per_byte = static_cast<avr_cycle_count_t>(byte_cycles());
}

void FirmwareSim::Impl::on_uart_out(std::uint8_t b) {
  chip_baud();
  bool fe = false;
  const std::uint8_t got = resample_byte(b, st.chip_baud, o.host_baud, fe);
  if (got != b || fe) ++st.line_errors;
  // A framing error reaches a host in raw mode (no IGNPAR, no PARMRK) as a NUL byte (termios(3)).
  const char c = fe ? '\0' : static_cast<char>(got);
  out_line.push_back(c);
  if (b == '\n') status_line_done();  // the chip's frame ends here, whatever the host makes of it
}

void FirmwareSim::Impl::status_line_done() {
  ++st.frames;
  StatusSeen s{next_trigger_t, now(), next_true_mm, false, -1, 0, 0};
  next_true_mm = -1.0;
  if (o.corrupt_every && st.frames % o.corrupt_every == 0 && out_line.size() > 4) {
    out_line[3] = static_cast<char>(out_line[3] ^ 0x01);  // a bit of seq's first digit: still a digit
    ++st.frames_corrupted;
  }
  const robot::Decoded d = robot::decode(out_line);
  if (d.kind == robot::Decoded::Kind::status) {
    s = {s.t_trigger, s.t_sent, s.true_mm, true, static_cast<long>(d.status.cmd), static_cast<long>(d.status.dist),
         static_cast<int>(d.status.flags)};
  }
  st.status.push_back(s);
  // Lockstep waits for the line the host sends after reading this frame: take in what it sent
  // before (a hello, a retry) first, so that such a line cannot stand in for the reply.
  if (!poll_host(0)) end = "host disconnected";
  if (!port->write_all(out_line, 1000)) end = "host disconnected (" + port->error() + ")";
  out_line.clear();
  lines_before_reply = host_lines;
  if (o.lockstep_timeout_ms > 0) awaiting_reply = true;
}

void FirmwareSim::Impl::queue_host_bytes(const char* p, std::size_t n) {
  host_buf.append(p, n);
  for (std::size_t nl; (nl = host_buf.find('\n')) != std::string::npos;) {
    std::string line = host_buf.substr(0, nl + 1);
    host_buf.erase(0, nl + 1);
    ++host_lines;
    const robot::Decoded d = robot::decode(line);
    const bool is_command = d.kind == robot::Decoded::Kind::command;
    if (is_command) ++st.commands;
    bool corrupted = false;
    if (o.corrupt_every && host_lines % o.corrupt_every == 0 && line.size() > 4) {
      line[3] = static_cast<char>(line[3] ^ 0x01);
      corrupted = true;
      ++st.commands_corrupted;
    }
    to_chip.insert(to_chip.end(), line.begin(), line.end());
    line_meta.push_back({is_command ? static_cast<long>(d.command.seq) : -1, corrupted});
  }
  start_feeding();
}

void FirmwareSim::Impl::start_feeding(bool at_trigger) {
  if (feeding || to_chip.empty()) return;
  if (o.reply_at_trigger && !at_trigger) {
    held = true;  // on_trigger() starts the line
    return;
  }
  held = false;
  feeding = true;
  const double delay_ms = at_trigger ? 0.1 : o.reply_delay_ms;
  const double earliest = static_cast<double>(avr->cycle) + delay_ms * 1e-3 * kFcpu;
  next_byte_at = std::max(next_byte_at, earliest);  // after the line's last byte
  avr_cycle_timer_register(
      avr, static_cast<avr_cycle_count_t>(next_byte_at) - avr->cycle,
      [](avr_t*, avr_cycle_count_t when, void* p) { return static_cast<Impl*>(p)->feed_next(when); }, this);
}

avr_cycle_count_t FirmwareSim::Impl::feed_next(avr_cycle_count_t when) {
  // A byte's start bit begins now: it reaches simavr's UART, which raises RXC one byte time (at
  // the chip's rate) later, when the chip's receiver has sampled its stop bit.
  chip_baud();
  if (xoff) {  // cannot happen with the byte time corrected (counted, should it)
    ++st.flow_stalls;
    next_byte_at = static_cast<double>(when) + byte_cycles();
    return static_cast<avr_cycle_count_t>(next_byte_at);
  }
  bool fe = false;
  const std::uint8_t sent = to_chip.front();
  to_chip.pop_front();
  const std::uint8_t got = resample_byte(sent, o.host_baud, st.chip_baud > 0 ? st.chip_baud : o.host_baud, fe);
  if (got != sent || fe) ++st.line_errors;
  avr_raise_irq(uart_in, got);
  next_byte_at = static_cast<double>(when) + byte_cycles();
  if (got == '\n' && !line_meta.empty()) {
    st.deliveries.push_back({line_meta.front().seq, next_byte_at / kFcpu, line_meta.front().corrupted});
    line_meta.pop_front();
  }
  if (to_chip.empty()) {
    feeding = false;
    return 0;
  }
  return static_cast<avr_cycle_count_t>(next_byte_at);
}

bool FirmwareSim::Impl::poll_host(int timeout_ms) {
  pollfd pfd{port->fd(), POLLIN, 0};
  const int r = ::poll(&pfd, 1, timeout_ms);
  if (r < 0 && errno != EINTR) return false;
  if (r <= 0) return true;
  char buf[4096];
  const ssize_t n = ::read(port->fd(), buf, sizeof buf);
  if (n > 0) {
    queue_host_bytes(buf, static_cast<std::size_t>(n));
    return true;
  }
  return n < 0 && (errno == EAGAIN || errno == EINTR);  // 0 (end of file) or EIO: the host closed
}

FirmwareSim::FirmwareSim(SimOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.o = std::move(options);
  if (!(s.o.host_baud >= 300.0)) throw ValidationError("--host-baud", "must be >= 300");
  if (!(s.o.servo_speed > 0.0)) throw ValidationError("--servo-speed", "must be > 0");
  if (!(s.o.us_per_rad > 0.0)) throw ValidationError("--us-per-rad", "must be > 0");
  if (!(s.o.us_centre > 400.0 && s.o.us_centre < 2600.0)) throw ValidationError("--us-centre", "must be in (400, 2600) us");
  if (!(s.o.reply_delay_ms >= 0.0)) throw ValidationError("--reply-delay", "must be >= 0");
  if (s.o.lockstep_timeout_ms < 0) throw ValidationError("--lockstep-timeout", "must be >= 0");
  if (!std::isfinite(s.o.distance_origin)) throw ValidationError("--distance-origin", "must be finite");
  if (s.o.corrupt_every < 0) throw ValidationError("--corrupt-every", "must be >= 0 (0: never)");
  if (s.o.no_echo_after < 0) throw ValidationError("--no-echo-after", "must be >= 0 (0: never)");
  if (!(s.o.max_sim_time >= 0.0)) throw ValidationError("--max-sim-time", "must be >= 0 (0: until the host leaves)");
  if (s.o.connect_timeout_ms <= 0) throw ValidationError("--connect-timeout", "must be > 0");
  s.ep = robot::make_emulated_plant(s.o.plant);
  s.plant = std::make_unique<robot::ServoPlant>(s.ep.system, s.ep.x0, s.o.servo_limit, s.ep.servo_zero);
  s.load();
  s.wire();
}

FirmwareSim::~FirmwareSim() = default;

double FirmwareSim::hand_gait_rate(int direction) const {
  const auto sc = std::dynamic_pointer_cast<const ScooterSystem>(impl_->ep.system);
  if (!sc) return 0.0;
  return ScooterSystem(sc->params(), direction).references().at(0).rate;
}

SimStats FirmwareSim::serve(robot::LineChannel& port, const std::atomic<bool>* stop) {
  Impl& s = *impl_;
  s.port = &port;
  auto stopped = [&] { return stop && stop->load(); };
  auto done = [&](std::string why, Clock::time_point t0) {
    s.st.end = std::move(why);
    s.st.sim_time = s.now();
    s.st.wall_time = std::chrono::duration<double>(Clock::now() - t0).count();
    s.st.final_distance = s.plant->distance();
    return s.st;
  };
  // Wait for the host's first bytes (its hello), as the emulator does: an Uno resets when its
  // port opens, and starting with the hello in hand makes a lockstep run deterministic. Before
  // the slave is opened, the master reads as closed.
  const auto give_up = Clock::now() + std::chrono::milliseconds(s.o.connect_timeout_ms);
  while (s.host_lines == 0 && s.host_buf.empty()) {
    if (stopped()) return done("stopped", Clock::now());
    if (Clock::now() > give_up) return done("no host connected", Clock::now());
    if (!s.poll_host(100)) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const auto t0 = Clock::now();
  avr_cycle_count_t next_poll = 0;
  for (;;) {
    if (stopped()) return done("stopped", t0);
    for (int i = 0; i < 4096 && !s.awaiting_reply && s.end.empty(); ++i) {
      const int state = avr_run(s.avr);
      if (state == cpu_Done || state == cpu_Crashed)
        return done("the firmware stopped (simavr state " + std::to_string(state) + ")", t0);
    }
    if (!s.end.empty()) return done(s.end, t0);
    if (s.o.max_sim_time > 0 && s.now() >= s.o.max_sim_time) return done("max simulated time", t0);
    if (s.awaiting_reply) {
      // Lockstep: simulated time stands still until the host has answered (one line), or gives up.
      const auto until = Clock::now() + std::chrono::milliseconds(s.o.lockstep_timeout_ms);
      const long lines = s.lines_before_reply;
      while (s.host_lines == lines && Clock::now() < until) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
        if (!s.poll_host(static_cast<int>(std::max<long long>(1, left)))) return done("host disconnected", t0);
      }
      s.awaiting_reply = false;
    } else if (s.avr->cycle >= next_poll) {
      if (!s.poll_host(0)) return done("host disconnected", t0);
      next_poll = s.avr->cycle + kPlantTick;
    }
  }
}

}  // namespace hybridlearn::firmware_sim
