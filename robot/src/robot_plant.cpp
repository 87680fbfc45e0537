#include "hybridlearn/robot/robot_plant.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "hybridlearn/core/simulator.hpp"  // failure_message
#include "hybridlearn/robot/robot_system.hpp"

namespace hybridlearn::robot {

namespace {
std::int32_t to_milli(double v) {
  const double m = std::round(v * 1000.0);
  return static_cast<std::int32_t>(std::clamp(m, -2147483648.0, 2147483647.0));
}
}  // namespace

RobotPlant::RobotPlant(LineChannel& link, RobotPlantOptions options) : link_(link), o_(std::move(options)) {
  if (!o_.log) o_.log = [](const std::string& m) { std::fprintf(stderr, "%s\n", m.c_str()); };
}

RobotPlant::~RobotPlant() = default;

void RobotPlant::note(long count, const std::string& what) {
  // Every one of the first ten of a kind, then every hundredth: a noisy link cannot flood the log.
  if (count <= 10 || count % 100 == 0) o_.log("robot: " + what + " (" + std::to_string(count) + " so far)");
}

void RobotPlant::send(std::int32_t rate1, std::int32_t rate2) {
  CommandFrame c{seq_, last_seq_, rate1, rate2};
  seq_ = (seq_ + 1) % kSeqModulo;
  if (!link_.write_all(encode(c), std::max(o_.timeout_ms, 100)))
    throw LinkError("robot: cannot send to " + link_.name() + ": " + link_.error() + " (robot disconnected?)");
  ++stats_.commands;
}

void RobotPlant::stop() noexcept {
  try {
    if (link_.is_open()) link_.write_all(encode(CommandFrame{seq_, last_seq_, 0, 0}), 100);
    seq_ = (seq_ + 1) % kSeqModulo;
  } catch (...) {
  }
}

bool RobotPlant::reading_ok(const StatusFrame& f, std::string& why) const {
  if (f.flags & kFlagNoEcho) {
    why = "the distance sensor reported no echo";
    return false;
  }
  const double d = f.dist / 1000.0;
  if (!(d >= o_.distance_min && d <= o_.distance_max)) {
    why = "distance " + std::to_string(f.dist) + " mm outside [" + number_text(o_.distance_min * 1000) + ", " +
          number_text(o_.distance_max * 1000) + "] mm";
    return false;
  }
  const double p[2] = {f.pos1 / 1000.0, f.pos2 / 1000.0};
  const double lo = std::min(lower_, -o_.servo_reach), hi = std::max(upper_, o_.servo_reach);
  for (int j = 0; j < 2; ++j)
    if (p[j] < lo - o_.servo_tolerance || p[j] > hi + o_.servo_tolerance) {
      why = "servo " + std::to_string(j + 1) + " at " + number_text(p[j]) + " rad, outside its reach [" + number_text(lo) + ", " +
            number_text(hi) + "] rad";
      return false;
    }
  return true;
}

RobotPlant::Got RobotPlant::receive(int timeout_ms) {
  std::string line;
  const LineChannel::Read r = link_.read_line(timeout_ms, line);
  if (r == LineChannel::Read::timeout) return Got::timeout;
  if (r == LineChannel::Read::closed)
    throw LinkError("robot: the serial link " + link_.name() + " closed (" + link_.error() + "): robot disconnected?");
  Decoded d;
  if (r == LineChannel::Read::too_long) d.error = "too long (no newline within " + std::to_string(kMaxLine) + " bytes)";
  else d = decode(line);
  if (d.kind == Decoded::Kind::command) d.error = "a command frame came back (is the port looped back?)";
  if (d.kind != Decoded::Kind::status) {
    ++stats_.corrupt;
    ++skipped_since_good_;
    note(stats_.corrupt, "corrupt frame skipped: " + d.error);
    if (++consecutive_corrupt_ > o_.max_errors)
      throw LinkError("robot: " + std::to_string(consecutive_corrupt_) + " corrupt frames in a row on " + link_.name() +
                      " (last: " + d.error + "); wrong --baud?");
    return Got::bad;
  }
  consecutive_corrupt_ = 0;
  const StatusFrame& f = d.status;
  if (connected_) {
    const std::uint32_t gap = seq_distance(last_seq_, f.seq);
    if (gap == 0 || gap > kSeqModulo / 2) {
      ++stats_.stale;
      note(stats_.stale, "status frame " + std::to_string(f.seq) + " repeated or out of order after " +
                             std::to_string(last_seq_) + ": skipped");
      // A robot that only repeats itself must not keep the host busy forever either.
      if (++consecutive_bad_ > o_.max_errors)
        throw LinkError("robot: " + std::to_string(consecutive_bad_) + " bad readings in a row (last: status frame " +
                        std::to_string(f.seq) + " repeated or out of order)");
      return Got::bad;
    }
    // Frames missing from the sequence that were not already counted as corrupt lines.
    const long missing = static_cast<long>(gap) - 1 - skipped_since_good_;
    if (missing > 0) {
      stats_.lost += missing;
      note(stats_.lost, std::to_string(missing) + " status frame(s) lost before " + std::to_string(f.seq));
    }
    skipped_since_good_ = 0;
    last_seq_ = f.seq;  // received, good reading or not: the next one should follow it
    std::string why;
    const std::uint32_t dms = f.ts - last_.ts;  // modulo 2^32: the robot's clock may wrap
    if (dms == 0 || dms > 0x80000000u) why = "the robot's clock went backwards (" + std::to_string(last_.ts) + " -> " +
                                             std::to_string(f.ts) + " ms; robot reset?)";
    if (why.empty() && reading_ok(f, why)) {
      consecutive_bad_ = 0;
      ms_since_anchor_ += dms;
      last_ = f;
      ++stats_.frames;
      return Got::frame;
    }
    ++stats_.bad_readings;
    note(stats_.bad_readings, "bad reading in frame " + std::to_string(f.seq) + " skipped: " + why);
    if (++consecutive_bad_ > o_.max_errors)
      throw LinkError("robot: " + std::to_string(consecutive_bad_) + " bad readings in a row (last: " + why + ")");
    return Got::bad;
  }
  last_seq_ = f.seq;
  std::string why;
  if (!reading_ok(f, why)) {
    ++stats_.bad_readings;
    note(stats_.bad_readings, "bad reading in the first frame skipped: " + why);
    if (++consecutive_bad_ > o_.max_errors)
      throw LinkError("robot: " + std::to_string(consecutive_bad_) + " bad readings in a row (last: " + why + ")");
    return Got::bad;
  }
  consecutive_bad_ = 0;
  skipped_since_good_ = 0;
  last_ = f;
  ++stats_.frames;
  return Got::frame;
}

const StatusFrame& RobotPlant::connect() {
  if (connected_) return last_;
  link_.discard_input();
  send(0, 0);  // the hello: servos still until the learner's first controller
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(o_.startup_timeout_ms);
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0)
      throw LinkError("robot: no status frame from " + link_.name() + " within " + number_text(o_.startup_timeout_ms / 1000.0) +
                      " s of connecting (wrong port or --baud, or the robot is off?)");
    const Got g = receive(static_cast<int>(std::min<long long>(left, o_.timeout_ms)));
    if (g == Got::frame) break;
    if (g == Got::timeout) send(0, 0);  // the robot may have missed the hello while booting
    else send(0, 0);                    // answer every line, as in the run
  }
  connected_ = true;
  return last_;
}

double RobotPlant::angle(int servo) const { return (servo == 0 ? last_.pos1 : last_.pos2) / 1000.0; }
double RobotPlant::distance() const { return last_.dist / 1000.0; }

RobotPlant::Sample RobotPlant::sample_of(const StatusFrame& f) const {
  Sample s;
  s.t = t_base_ + ms_since_anchor_ / 1000.0;
  s.x1 = f.pos1 / 1000.0;
  s.x2 = f.pos2 / 1000.0;
  s.d = f.dist / 1000.0;
  s.r = r_base_ + direction_ * (s.d - d_anchor_);
  return s;
}

void RobotPlant::write(LearnerBatch& b, const Sample& s) const {
  b.x[b.at(0, 0)] = s.x1;
  b.x[b.at(1, 0)] = s.x2;
  b.x[b.at(2, 0)] = s.d;
  b.x[b.at(b.system().reward_row(), 0)] = s.r;
  b.t[0] = s.t;
}

void RobotPlant::anchor(LearnerBatch& b) {
  const auto* sys = dynamic_cast<const RobotSystem*>(&b.system());
  if (!sys) throw Error("the robot plant needs a RobotSystem batch, got system '" + std::string(b.system().name()) + "'");
  if (b.lanes() != 1) throw Error("the robot plant drives one robot: the batch must have 1 lane, got " + std::to_string(b.lanes()));
  direction_ = sys->direction();
  lower_ = sys->lower()[0];
  upper_ = sys->upper()[0];
  connect();
  t_base_ = b.t[0];
  ms_since_anchor_ = 0;
  r_base_ = b.x[b.at(sys->reward_row(), 0)];
  d_anchor_ = last_.dist / 1000.0;
  const Sample s = sample_of(last_);
  write(b, s);
  recent_.assign(1, s);
}

void RobotPlant::run(LearnerBatch& b, HitHandler& handler) {
  anchor(b);
  if (!b.active(0)) {
    stop();
    return;
  }
  const BatchShape& sh = b.shape();
  const int eta = sh.eta;
  const LaneBoundaries faces = lane_faces(b, 0);
  const auto S = static_cast<std::size_t>(b.stride());
  Sample prev = recent_.front();
  std::vector<double> gp(static_cast<std::size_t>(eta)), gn(static_cast<std::size_t>(eta));
  int timeouts_in_row = 0;
  const int hit_lane[1] = {0};
  while (b.active(0)) {
    send(to_milli(b.u[b.at(0, 0)]), to_milli(b.u[b.at(1, 0)]));  // one command per line received
    const Got g = receive(o_.timeout_ms);
    if (o_.interrupted && o_.interrupted->load()) throw LinkError("robot: interrupted");
    if (g == Got::timeout) {
      ++stats_.timeouts;
      if (++timeouts_in_row > o_.retries)
        throw LinkError("robot: no status frame from " + link_.name() + " for " + std::to_string(timeouts_in_row) +
                        " x " + number_text(o_.timeout_ms / 1000.0) + " s (robot silent; " + std::to_string(o_.retries) +
                        " retries)");
      note(stats_.timeouts, "no status frame within " + number_text(o_.timeout_ms / 1000.0) + " s: command resent");
      continue;
    }
    timeouts_in_row = 0;
    if (g == Got::bad) continue;
    const Sample now = sample_of(last_);
    recent_.push_back(now);
    while (recent_.size() > 2 && now.t - recent_[1].t >= o_.rate_window) recent_.erase(recent_.begin());
    // Guards at the previous and this frame, against the boundaries as they are now.
    const double xp[2] = {prev.x1, prev.x2}, xn[2] = {now.x1, now.x2};
    lane_guards(b, 0, xp, 1, gp.data());
    lane_guards(b, 0, xn, 1, gn.data());
    int hit = -1;
    double lambda = 2.0;
    for (int i = 0; i < eta; ++i) {
      if (!(gn[static_cast<std::size_t>(i)] >= 0.0)) continue;
      const double du = guard_rate(faces, i, &b.u[b.at(0, 0)], S);  // is the commanded motion outward?
      const double p = gp[static_cast<std::size_t>(i)], n = gn[static_cast<std::size_t>(i)];
      double l;
      if (p < 0.0) l = p / (p - n);  // crossed between the frames: (0, 1]
      else if (du > 0.0) l = 1.0;    // already outside and moving further out: the hit is now
      else continue;                 // outside but moving back in (an overshoot of the last hit)
      if (l < lambda) {
        lambda = l;
        hit = i;
      }
    }
    if (hit < 0) {
      write(b, now);
      prev = now;
      if (now.t - b.seg_t0[0] > b.params(0).max_segment_time)
        b.fail_lane(0, failure_message(b, 0, LaneFailure::beyond_max_segment_time, name(), b.seg_t0[0],
                                       0.0, "seconds of robot time: a servo stalled or blocked?"));
      continue;
    }
    Sample h;
    h.t = prev.t + lambda * (now.t - prev.t);
    h.x1 = prev.x1 + lambda * (now.x1 - prev.x1);
    h.x2 = prev.x2 + lambda * (now.x2 - prev.x2);
    h.d = prev.d + lambda * (now.d - prev.d);
    h.r = prev.r + lambda * (now.r - prev.r);
    write(b, h);
    b.hit[0] = hit;
    const Sample& old = recent_.front();
    b.sys_params[b.at(0, 0)] = now.t > old.t ? (now.d - old.d) / (now.t - old.t) : 0.0;
    ++b.steps[0];
    handler.on_hits(b, hit_lane);
    prev = now;  // the next segment is tested from where the robot really is
  }
  stop();
}

}  // namespace hybridlearn::robot
