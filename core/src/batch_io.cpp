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

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {

namespace {

constexpr char kMagic[8] = {'H', 'L', 'B', 'A', 'T', 'C', 'H', '\n'};
constexpr std::uint32_t kOrder = 0x01020304u;

struct Section {
  const char* name;
  void* data;  // written only on load
  std::size_t elem;
  std::size_t count;
  BufferRole role;
};

// The saved buffers, in file order: every buffer of the batch's lists but the caches.
std::vector<Section> sections(const LearnerBatch& b) {
  std::vector<Section> out;
  b.for_each_buffer([&out](const char* name, const auto& v, BufferRole role) {
    if (role != BufferRole::cache)
      out.push_back({name, const_cast<void*>(static_cast<const void*>(v.data())), sizeof(v[0]), v.size(), role});
  });
  return out;
}

// A result slot's saved fields, for the writer and the reader alike, in their save slots' order
// (core/result.hpp: the record's historic order, whatever the list's).
template <class IO>
void result_fields(IO& io, LaneResult& r) {
  std::vector<std::function<void()>> by_slot;
  r.for_each_field([&](const char*, auto& v, ResultKind, ResultColumn, int save) {
    if (save < 0) return;
    if (by_slot.size() <= static_cast<std::size_t>(save)) by_slot.resize(static_cast<std::size_t>(save) + 1);
    by_slot[static_cast<std::size_t>(save)] = [&io, &v] { io.field(v); };
  });
  for (auto& f : by_slot) f();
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
  void field(const std::string& s) { str(s); }
  void field(const std::vector<double>& v) {
    pod<std::uint64_t>(v.size());
    raw(v.data(), v.size() * sizeof(double));
  }
  void field(long v) { pod<std::int64_t>(v); }
  void field(bool v) { pod<std::uint8_t>(v ? 1 : 0); }
  void field(LearnerStatus v) { pod<std::uint8_t>(v == LearnerStatus::failed ? 1 : 0); }
  template <class T>
  void field(T v) { pod(v); }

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
  void field(std::string& s) { s = str("a failure message", 1 << 16); }
  void field(std::vector<double>& v) {
    const auto n = pod<std::uint64_t>("an evaluation count");
    if (n > (1u << 26)) throw ValidationError(who_, "is corrupt (an evaluation count of " + std::to_string(n) + ")");
    v.resize(static_cast<std::size_t>(n));
    raw(v.data(), v.size() * sizeof(double), "evaluation rates");
  }
  void field(long& v) { v = static_cast<long>(pod<std::int64_t>("a result")); }
  void field(bool& v) { v = pod<std::uint8_t>("a result") != 0; }
  void field(LearnerStatus& v) { v = pod<std::uint8_t>("a result") != 0 ? LearnerStatus::failed : LearnerStatus::ok; }
  template <class T>
  void field(T& v) { v = pod<T>("a result"); }

 private:
  std::istream& i_;
  const std::string& who_;
};

}  // namespace

void save_batch_state(const LearnerBatch& b, std::ostream& out) {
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
  for (LaneResult r : b.results) result_fields(w, r);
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

namespace {

void read_header(Reader& r, const LearnerBatch& b, const std::string& who) {
  char magic[sizeof kMagic];
  r.raw(magic, sizeof magic, "the header");
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) throw ValidationError(who, "is not a hybridlearn learner state");
  const auto version = r.pod<std::uint32_t>("the version");
  if (version != kBatchStateVersion)
    throw ValidationError(who, "has version " + std::to_string(version) + ", this build reads version " +
                                   std::to_string(kBatchStateVersion) + " only");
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
}

// Reads every section; a param buffer must equal this batch's (the same problem). Returns the
// state and stat buffers' bytes, in section order, to be copied in once the whole file is good.
std::vector<std::vector<unsigned char>> read_sections(Reader& r, const std::vector<Section>& secs, const std::string& who) {
  const auto n_sec = r.pod<std::uint32_t>("the section count");
  if (n_sec != secs.size()) throw ValidationError(who, "is corrupt (section count)");
  std::vector<std::vector<unsigned char>> bytes;
  for (const Section& s : secs) {
    const std::string name = r.str("a section name", 64);
    if (name != s.name) throw ValidationError(who, "is corrupt (section '" + name + "' where '" + s.name + "' belongs)");
    const auto elem = r.pod<std::uint32_t>(s.name);
    const auto count = r.pod<std::uint64_t>(s.name);
    if (elem != s.elem || count != s.count) throw ValidationError(who, std::string("is corrupt (size of ") + s.name + ")");
    std::vector<unsigned char>& v = bytes.emplace_back(s.elem * s.count);
    r.raw(v.data(), v.size(), s.name);
    if (s.role == BufferRole::param && !v.empty() && std::memcmp(v.data(), s.data, v.size()) != 0)
      throw ValidationError(who, std::string("was saved for a different problem (its ") + s.name +
                                     " differ: use the same --seed and set-up options)");
  }
  return bytes;
}

}  // namespace

// Nothing of the batch changes unless the whole file is good.
void load_batch_state(LearnerBatch& b, std::istream& in, const std::string& who) {
  Reader r(in, who);
  read_header(r, b, who);
  const auto secs = sections(b);
  const auto bytes = read_sections(r, secs, who);
  std::vector<LaneResult> results(b.results.size());
  for (LaneResult& res : results) result_fields(r, res);
  for (std::size_t i = 0; i < secs.size(); ++i)
    if (!bytes[i].empty()) std::memcpy(secs[i].data, bytes[i].data(), bytes[i].size());  // best_q may have no rows
  b.results = std::move(results);
  for (int l = 0; l < b.lanes(); ++l) b.rebuild_caches(l);
}

void load_batch_state(LearnerBatch& b, const std::string& path, const std::string& who) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ValidationError(who, "cannot read '" + path + "'");
  load_batch_state(b, in, who + " " + path);
}

}  // namespace hybridlearn
