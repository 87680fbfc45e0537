#include "hybridlearn/robot/emulator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/robot/protocol.hpp"
#include "hybridlearn/systems/registry.hpp"
#include "hybridlearn/systems/scooter.hpp"

namespace hybridlearn::robot {

namespace {
std::shared_ptr<const HybridSystem> checked_plant(std::shared_ptr<const HybridSystem> plant) {
  if (!plant) throw ValidationError("emulator", "no plant");
  if (plant->n_internal() != 2 || plant->n_input() != 2 || plant->n_external() < 1)
    throw ValidationError("--plant", "the emulator needs n_I = 2 servo angles, m = 2 rates and a distance; '" +
                                         std::string(plant->name()) + "' has n_I = " + std::to_string(plant->n_internal()) +
                                         ", m = " + std::to_string(plant->n_input()));
  return plant;
}
}  // namespace

ServoPlant::ServoPlant(std::shared_ptr<const HybridSystem> plant, const Eigen::VectorXd& x0, double servo_limit,
                       std::array<double, 2> servo_zero, Eigen::VectorXd params)
    : sys_(checked_plant(std::move(plant))), zero_(servo_zero) {
  if (x0.size() != sys_->n_state()) throw ValidationError("emulator", "initial state has the wrong size");
  x_ = Eigen::VectorXd::Zero(sys_->n_ode());
  x_.head(sys_->n_state()) = x0;
  p_ = params.size() ? params : Eigen::VectorXd::Zero(std::max(1, sys_->n_params()));
  u_ = Eigen::VectorXd::Zero(2);
  if (!(servo_limit > 0.0)) throw ValidationError("--servo-limit", "must be > 0");
  const Eigen::Vector2d zero(zero_[0], zero_[1]);
  if (!zero.allFinite()) throw ValidationError("servo_zero", "must be finite");
  const Eigen::Vector2d lim = Eigen::Vector2d::Constant(servo_limit);
  lo_ = sys_->lower().head(2).cwiseMax(zero - lim);
  hi_ = sys_->upper().head(2).cwiseMin(zero + lim);
  if (!(lo_.array() < hi_.array()).all()) throw ValidationError("--servo-limit", "no servo range left inside the plant's bounds");
}

void ServoPlant::step(const Eigen::Vector2d& u, double h) {
  // Classic RK4 on one lane (stride 1); the servos stop at the system's bounds.
  u_ = u;
  const int n = sys_->n_ode();
  Eigen::VectorXd k1(n), k2(n), k3(n), k4(n), y(n);
  const double* p = sys_->n_params() ? p_.data() : nullptr;
  sys_->flow(1, 1, x_.data(), u_.data(), p, k1.data());
  y = x_ + 0.5 * h * k1;
  sys_->flow(1, 1, y.data(), u_.data(), p, k2.data());
  y = x_ + 0.5 * h * k2;
  sys_->flow(1, 1, y.data(), u_.data(), p, k3.data());
  y = x_ + h * k3;
  sys_->flow(1, 1, y.data(), u_.data(), p, k4.data());
  x_ += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  for (int j = 0; j < 2; ++j) x_[j] = std::clamp(x_[j], lo_[j], hi_[j]);
}

EmulatedPlant make_emulated_plant(const std::string& name) {
  EmulatedPlant e;
  try {
    const SystemDescriptor& d = find_system(name);
    SystemCache cache;
    e.system = d.build(SystemKeys(d, {}), cache).system;
  } catch (const ValidationError& err) {
    throw ValidationError("--plant", err.reason());
  }
  e.x0 = Eigen::VectorXd::Zero(e.system->n_state());
  if (auto sc = std::dynamic_pointer_cast<const ScooterSystem>(e.system)) {
    for (int j = 0; j < 2; ++j) {
      const auto J = static_cast<std::size_t>(j);
      e.servo_zero[J] = 0.5 * (sc->params().theta_min[J] + sc->params().theta_max[J]);
      e.x0[j] = e.servo_zero[J];  // both servos start at their centres
    }
  }
  return e;
}

RobotEmulator::RobotEmulator(std::shared_ptr<const HybridSystem> plant, Eigen::VectorXd x0, EmulatorOptions options,
                             Eigen::VectorXd params)
    : o_(options), plant_(std::move(plant), x0, o_.servo_limit, o_.servo_zero, std::move(params)) {
  if (!(o_.dt > 0.0 && std::isfinite(o_.dt))) throw ValidationError("--dt", "must be finite and > 0");
  if (o_.substeps < 1) throw ValidationError("--substeps", "must be at least 1");
  if (!(o_.time_scale >= 0.0)) throw ValidationError("--time-scale", "must be >= 0 (0: lockstep)");
}

EmulatorStats RobotEmulator::serve(LineChannel& port, const std::atomic<bool>* stop) {
  using Clock = std::chrono::steady_clock;
  EmulatorStats st;
  auto stopped = [&] { return stop && stop->load(); };
  std::uint32_t cmd_seq = 0;
  double last_cmd_t = 0.0, t = 0.0;
  auto done = [&](std::string why) {
    st.end = std::move(why);
    st.sim_time = t;
    return st;
  };
  auto apply = [&](const std::string& line) {
    const Decoded d = decode(line);
    if (d.kind != Decoded::Kind::command) {
      ++st.bad_commands;
      return false;
    }
    ++st.commands;
    cmd_seq = d.command.seq;
    u_[0] = d.command.rate1 / 1000.0;
    u_[1] = d.command.rate2 / 1000.0;
    last_cmd_t = t;
    return true;
  };
  // Wait for the host: before anyone opens the slave, the master reads as closed.
  const auto give_up = Clock::now() + std::chrono::milliseconds(o_.connect_timeout_ms);
  for (std::string line;;) {
    if (stopped()) return done("stopped");
    if (Clock::now() > give_up) return done("no host connected");
    const auto r = port.read_line(100, line);
    if (r == LineChannel::Read::closed) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    else if (r == LineChannel::Read::line && apply(line)) break;
  }
  auto tick = Clock::now();
  for (long n = 1;; ++n) {  // n: the number of the frame about to be sent
    if (stopped()) return done("stopped");
    if (o_.hang_up_after && n > o_.hang_up_after) {
      port.close();
      return done("hung up after " + std::to_string(o_.hang_up_after) + " frames (as asked)");
    }
    if (o_.max_frames && n > o_.max_frames) return done("max frames");
    if (o_.go_silent_after && n > o_.go_silent_after) {
      // A silent robot: read and ignore until the host goes away.
      for (std::string line;;) {
        if (stopped()) return done("stopped (silent)");
        if (port.read_line(200, line) == LineChannel::Read::closed) return done("host disconnected (silent)");
      }
    }
    StatusFrame f;
    f.seq = static_cast<std::uint32_t>((n - 1) % kSeqModulo);
    f.ts = static_cast<std::uint32_t>(std::llround(t * 1000.0));
    f.cmd = cmd_seq;
    auto milli = [](double v) { return static_cast<std::int32_t>(std::clamp(std::round(v * 1000.0), -2e9, 2e9)); };
    f.pos1 = milli(plant_.angle(0));
    f.pos2 = milli(plant_.angle(1));
    f.dist = milli(plant_.distance() + o_.distance_origin);
    for (int j = 0; j < 2; ++j)
      if (plant_.at_limit(j)) f.flags |= kFlagServoLimit;
    if ((o_.bad_reading_every && n % o_.bad_reading_every == 0) || (o_.bad_reading_after && n > o_.bad_reading_after)) {
      f.flags |= kFlagNoEcho;
      f.dist = 0;
    }
    std::string line = encode(f);
    if (o_.corrupt_every && n % o_.corrupt_every == 0) line[3] = static_cast<char>(line[3] ^ 0x01);  // a digit of seq
    if (!port.write_all(line, 1000)) return done("host disconnected (" + port.error() + ")");
    ++st.frames;
    // The host's reply.
    bool replied = false;
    if (o_.time_scale == 0.0) {
      const auto until = Clock::now() + std::chrono::milliseconds(o_.lockstep_timeout_ms);
      for (std::string in; !replied;) {
        const int left = static_cast<int>(std::max<long long>(
            0, std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count()));
        const auto r = port.read_line(left, in);
        if (r == LineChannel::Read::closed) return done("host disconnected");
        if (r == LineChannel::Read::timeout) break;
        if (r == LineChannel::Read::line) replied = apply(in);
      }
    } else {
      tick += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.dt / o_.time_scale));
      for (std::string in;;) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(tick - Clock::now()).count();
        if (left <= 0) break;
        const auto r = port.read_line(static_cast<int>(left), in);
        if (r == LineChannel::Read::closed) return done("host disconnected");
        if (r == LineChannel::Read::line && apply(in)) replied = true;
      }
    }
    if (!replied) ++st.missed_replies;
    if (t - last_cmd_t > o_.watchdog) u_.setZero();  // the firmware's watchdog
    const double h = o_.dt / o_.substeps;
    for (int s = 0; s < o_.substeps; ++s) plant_.step(u_, h);
    t += o_.dt;
  }
}

}  // namespace hybridlearn::robot
