#include "hybridlearn/core/batch_io.hpp"

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <istream>
#include <ostream>
#include <vector>

#include "hybridlearn/core/error.hpp"
#include "hybridlearn/core/learner.hpp"

namespace hybridlearn {

namespace {

constexpr char kMagic[8] = {'H', 'L', 'B', 'A', 'T', 'C', 'H', '\n'};
constexpr std::uint32_t kOrder = 0x01020304u;

struct Section {
  const char* name;
  void* data;
  std::size_t elem;
  std::size_t count;
  bool constant;  // a problem buffer: compared on load, not restored
};

template <class T>
Section sec(const char* name, AlignedVector<T>& v, bool constant = false) {
  return {name, v.data(), sizeof(T), v.size(), constant};
}

// The buffers of a batch, in file order. Caches (valid_bits, inward_bits, vmax, varg,
// undertried, pair_var, corner_eps) are derived: not saved.
std::vector<Section> sections(LearnerBatch& b) {
  return {sec("x", b.x),
          sec("t", b.t),
          sec("u", b.u),
          sec("sys_params", b.sys_params),
          sec("hit", b.hit),
          sec("seg_t0", b.seg_t0),
          sec("seg_r0", b.seg_r0),
          sec("controllers", b.controllers, true),
          sec("normals", b.normals, true),
          sec("centre", b.centre, true),
          sec("offsets", b.offsets),
          sec("offset_min", b.offset_min, true),
          sec("offset_max", b.offset_max, true),
          sec("pending_step", b.pending_step),
          sec("valid", b.valid, true),
          sec("q", b.q),
          sec("q_hist", b.q_hist),
          sec("q_count", b.q_count),
          sec("v_hist", b.v_hist),
          sec("v_count", b.v_count),
          sec("beta", b.beta),
          sec("xi", b.xi),
          sec("rng", b.rng),
          sec("phase", b.phase),
          sec("explored", b.explored),
          sec("hits", b.hits),
          sec("explore_hits", b.explore_hits),
          sec("streak", b.streak),
          sec("converged_at", b.converged_at),
          sec("cycle_ring", b.cycle_ring),
          sec("eval_hits", b.eval_hits),
          sec("eval_t0", b.eval_t0),
          sec("eval_r0", b.eval_r0),
          sec("steps", b.steps),
          sec("rhs_evals", b.rhs_evals),
          sec("corner_fallbacks", b.corner_fallbacks)};
}

std::vector<std::int32_t> shape_words(const LearnerBatch& b) {
  const BatchShape& s = b.shape();
  return {s.n_internal, s.n_external, s.n_input, s.n_params, s.eta, s.k, s.window, s.period, s.cycle_window,
          b.lanes(),    b.stride()};
}

class Writer {
 public:
  explicit Writer(std::ostream& o) : o_(o) {}
  void raw(const void* p, std::size_t n) { o_.write(static_cast<const char*>(p), static_cast<std::streamsize>(n)); }
  template <class T>
  void pod(T v) { raw(&v, sizeof v); }
  void str(const std::string& s) {
    pod<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    raw(s.data(), s.size());
  }

 private:
  std::ostream& o_;
};

class Reader {
 public:
  Reader(std::istream& i, const std::string& who) : i_(i), who_(who) {}
  void raw(void* p, std::size_t n, const char* what) {
    i_.read(static_cast<char*>(p), static_cast<std::streamsize>(n));
    if (static_cast<std::size_t>(i_.gcount()) != n)
      throw ValidationError(who_, std::string("is truncated (reading ") + what + ")");
  }
  template <class T>
  T pod(const char* what) {
    T v;
    raw(&v, sizeof v, what);
    return v;
  }
  std::string str(const char* what, std::size_t max) {
    const auto n = pod<std::uint32_t>(what);
    if (n > max) throw ValidationError(who_, std::string("is corrupt (") + what + " of length " + std::to_string(n) + ")");
    std::string s(n, '\0');
    raw(s.data(), n, what);
    return s;
  }

 private:
  std::istream& i_;
  const std::string& who_;
};

}  // namespace

void save_batch_state(const LearnerBatch& cb, std::ostream& out) {
  LearnerBatch& b = const_cast<LearnerBatch&>(cb);  // sections() only reads here
  Writer w(out);
  w.raw(kMagic, sizeof kMagic);
  w.pod<std::uint32_t>(kBatchStateVersion);
  w.pod<std::uint32_t>(kOrder);
  const auto shape = shape_words(b);
  w.pod<std::uint32_t>(static_cast<std::uint32_t>(shape.size()));
  for (auto v : shape) w.pod(v);
  const auto secs = sections(b);
  w.pod<std::uint32_t>(static_cast<std::uint32_t>(secs.size()));
  for (const Section& s : secs) {
    w.str(s.name);
    w.pod<std::uint32_t>(static_cast<std::uint32_t>(s.elem));
    w.pod<std::uint64_t>(s.count);
    w.raw(s.data, s.elem * s.count);
  }
  for (const LaneResult& r : b.results) {
    w.pod(r.seed);
    w.pod<std::uint8_t>(r.converged);
    w.pod<std::int64_t>(r.iterations);
    w.pod<std::int64_t>(r.learning_hits);
    w.pod<std::int64_t>(r.explore_hits);
    w.pod(r.greedy_rate);
    w.pod(r.sim_time);
    w.pod<std::int64_t>(r.integrator_steps);
    w.pod<std::int64_t>(r.rhs_evals);
    w.pod<std::int64_t>(r.corner_fallbacks);
    w.pod<std::uint8_t>(r.failed);
    w.str(r.failure);
  }
}

void save_batch_state(const LearnerBatch& b, const std::string& path, const std::string& who) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw ValidationError(who, "cannot write '" + tmp + "'");
    save_batch_state(b, out);
    out.flush();
    if (!out) throw ValidationError(who, "writing '" + tmp + "' failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw ValidationError(who, "cannot rename '" + tmp + "' to '" + path + "': " + std::strerror(errno));
}

void load_batch_state(LearnerBatch& b, std::istream& in, const std::string& who) {
  Reader r(in, who);
  char magic[sizeof kMagic];
  r.raw(magic, sizeof magic, "the header");
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) throw ValidationError(who, "is not a hybridlearn learner state");
  const auto version = r.pod<std::uint32_t>("the version");
  if (version != kBatchStateVersion)
    throw ValidationError(who, "has version " + std::to_string(version) + ", this build reads version " +
                                   std::to_string(kBatchStateVersion));
  if (r.pod<std::uint32_t>("the byte order") != kOrder) throw ValidationError(who, "was written on a machine of another byte order");
  const auto want = shape_words(b);
  const auto n_shape = r.pod<std::uint32_t>("the shape");
  if (n_shape != want.size()) throw ValidationError(who, "is corrupt (shape)");
  static const char* const names[] = {"n_I", "n_E", "m", "system parameters", "eta", "k", "sigma_n2 window",
                                      "limit-cycle period", "converge window", "lanes", "stride"};
  for (std::size_t i = 0; i < want.size(); ++i) {
    const auto v = r.pod<std::int32_t>("the shape");
    if (v != want[i])
      throw ValidationError(who, std::string("was saved for ") + names[i] + " = " + std::to_string(v) + ", this run has " +
                                     std::to_string(want[i]));
  }
  auto secs = sections(b);
  const auto n_sec = r.pod<std::uint32_t>("the section count");
  if (n_sec != secs.size()) throw ValidationError(who, "is corrupt (section count)");
  std::vector<unsigned char> scratch;
  for (Section& s : secs) {
    const std::string name = r.str("a section name", 64);
    if (name != s.name) throw ValidationError(who, "is corrupt (section '" + name + "' where '" + s.name + "' belongs)");
    const auto elem = r.pod<std::uint32_t>(s.name);
    const auto count = r.pod<std::uint64_t>(s.name);
    if (elem != s.elem || count != s.count) throw ValidationError(who, std::string("is corrupt (size of ") + s.name + ")");
    const std::size_t n = s.elem * s.count;
    if (s.constant) {
      scratch.resize(n);
      r.raw(scratch.data(), n, s.name);
      if (std::memcmp(scratch.data(), s.data, n) != 0)
        throw ValidationError(who, std::string("was saved for a different problem (its ") + s.name +
                                       " differ: use the same --seed and set-up options)");
    } else {
      r.raw(s.data, n, s.name);
    }
  }
  for (LaneResult& res : b.results) {
    res.seed = r.pod<std::uint64_t>("a result");
    res.converged = r.pod<std::uint8_t>("a result") != 0;
    res.iterations = r.pod<std::int64_t>("a result");
    res.learning_hits = r.pod<std::int64_t>("a result");
    res.explore_hits = r.pod<std::int64_t>("a result");
    res.greedy_rate = r.pod<double>("a result");
    res.sim_time = r.pod<double>("a result");
    res.integrator_steps = r.pod<std::int64_t>("a result");
    res.rhs_evals = r.pod<std::int64_t>("a result");
    res.corner_fallbacks = r.pod<std::int64_t>("a result");
    res.failed = r.pod<std::uint8_t>("a result") != 0;
    res.failure = r.str("a failure message", 1 << 16);
  }
  for (int l = 0; l < b.lanes(); ++l) Learner::rebuild_caches(b, l);
}

void load_batch_state(LearnerBatch& b, const std::string& path, const std::string& who) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ValidationError(who, "cannot read '" + path + "'");
  load_batch_state(b, in, who + " " + path);
}

}  // namespace hybridlearn
