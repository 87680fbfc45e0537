#include "hybridlearn/sweep/runner.hpp"

#include <sys/stat.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/trace_csv.hpp"
#include "hybridlearn/base/simd_target.hpp"
#include "hybridlearn/sweep/results.hpp"

#ifndef HYBRIDLEARN_VERSION
#define HYBRIDLEARN_VERSION "unknown"
#endif
#ifndef HYBRIDLEARN_GIT_COMMIT
#define HYBRIDLEARN_GIT_COMMIT "unknown"
#endif

namespace hybridlearn {
namespace fs = std::filesystem;
namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

void make_dirs(const std::string& dir, const std::string& culprit) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw ValidationError(culprit, "cannot create directory '" + dir + "': " + ec.message());
  if (::access(dir.c_str(), W_OK) != 0)
    throw ValidationError(culprit, "directory '" + dir + "' is not writable: " + std::strerror(errno));
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ValidationError(path, std::string("cannot read: ") + std::strerror(errno));
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw ValidationError(path, std::string("not valid JSON: ") + e.what());
  }
}

template <class T>
T json_get(const nlohmann::json& j, const char* key, const std::string& file) {
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw ValidationError(file, std::string("missing or malformed field '") + key + "'");
  }
}

nlohmann::json machine_json() {
  nlohmann::json m;
  utsname u{};
  if (::uname(&u) == 0) {
    m["hostname"] = u.nodename;
    m["system"] = std::string(u.sysname) + " " + u.release;
    m["arch"] = u.machine;
  }
  m["hardware_threads"] = std::thread::hardware_concurrency();
  return m;
}

// The ceilings of the learners of `idx` whose point asks for one (search.ceiling), in index
// order, each search parallel across the run's threads; NaN where every candidate failed.
std::map<int, double> search_ceilings(const SweepConfig& c, const std::vector<int>& idx, const IntegratorFactory& factory,
                                      const RunOptions& o) {
  std::map<int, double> out;
  for (int i : idx) {
    const SweepPoint& p = c.points[static_cast<std::size_t>(c.point_of(i))];
    if (!p.search.ceiling) continue;
    if (o.cancel && o.cancel->load()) break;
    SearchOptions s = p.search;
    s.threads = o.threads;
    try {
      out[i] = search_policy(p.make_problem(c.seed_of(i)), p.params, factory, s, c.seed_of(i)).ceiling;
    } catch (const Error&) {
      out[i] = std::numeric_limits<double>::quiet_NaN();
    }
  }
  return out;
}

}  // namespace

ShardSpec parse_shard(const std::string& text, const std::string& culprit) {
  const auto slash = text.find('/');
  ShardSpec s;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t a = 0, b = 0;
    s.index = std::stoi(text.substr(0, slash), &a);
    s.count = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1) throw std::invalid_argument("trailing text");
  } catch (const std::exception&) {
    throw ValidationError(culprit, "expected I/N (shard I of N, 0 <= I < N), got '" + text + "'");
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count)
    throw ValidationError(culprit, "expected 0 <= I < N, got '" + text + "'");
  return s;
}

std::vector<int> shard_learners(const SweepConfig& c, ShardSpec shard) {
  std::vector<int> v;
  for (int i = shard.index; i < c.learner_count(); i += shard.count) v.push_back(i);
  return v;
}

namespace {
std::map<std::string, int> shape_ids(const SweepConfig& c) {
  std::map<std::string, int> shape_id;
  for (const SweepPoint& p : c.points) shape_id.emplace(p.shape_key, static_cast<int>(shape_id.size()));
  return shape_id;
}
}  // namespace

std::vector<std::vector<int>> training_order(const SweepConfig& c, const std::vector<int>& learners) {
  std::vector<std::string> integ_keys;
  auto key_of = [&c](int i) {
    const IntegratorSpec& s = c.points[static_cast<std::size_t>(c.point_of(i))].integrator;
    return s.name + "/" + to_string(ConfigValue{s.rtol}) + "/" + to_string(ConfigValue{s.atol});
  };
  for (int i : learners)
    if (std::find(integ_keys.begin(), integ_keys.end(), key_of(i)) == integ_keys.end()) integ_keys.push_back(key_of(i));
  const std::map<std::string, int> shape_id = shape_ids(c);
  std::vector<std::vector<int>> out;
  for (const std::string& ik : integ_keys) {
    std::vector<int> idx;
    for (int i : learners)
      if (key_of(i) == ik) idx.push_back(i);
    // Keep shapes together so batches fill up (order inside a shape stays by index).
    std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) {
      return shape_id.at(c.points[static_cast<std::size_t>(c.point_of(a))].shape_key) <
             shape_id.at(c.points[static_cast<std::size_t>(c.point_of(b))].shape_key);
    });
    out.push_back(std::move(idx));
  }
  return out;
}

std::vector<std::vector<int>> batches_of(const SweepConfig& c, const std::vector<int>& learners, int batch) {
  const std::map<std::string, int> shape_id = shape_ids(c);
  std::vector<std::vector<int>> out;
  for (const std::vector<int>& idx : training_order(c, learners)) {
    const auto point = [&](int j) -> const SweepPoint& {
      return c.points[static_cast<std::size_t>(c.point_of(idx[static_cast<std::size_t>(j)]))];
    };
    LearnerSource src;  // the learners' cut only: what run_learners hands train_parallel
    src.count = static_cast<int>(idx.size());
    src.params = [&](int j) { return point(j).params; };
    src.group = [&](int j) { return shape_id.at(point(j).shape_key); };
    const std::vector<int> starts = chunk_starts(src, batch > 0 ? batch : c.batch);
    for (std::size_t k = 0; k + 1 < starts.size(); ++k)
      out.emplace_back(idx.begin() + starts[k], idx.begin() + starts[k + 1]);
  }
  return out;
}

RunOptions sweep_run_options(const SweepConfig& c, const SweepOptions& o, const std::string& dir, SnapshotStore& snapshots) {
  RunOptions ro;
  ro.threads = o.threads;
  ro.batch = o.batch;
  ro.trace_dir = dir + "/traces";
  ro.cancel = o.cancel;
  ro.snapshots = &snapshots;
  ro.snapshot_interval_s = o.snapshot_interval_s >= 0.0 ? o.snapshot_interval_s : c.snapshot_interval_s;
  ro.snapshot_now = o.snapshot_now;
  if (c.policies) {
    make_dirs(dir + "/policies", "output.policies");
    ro.on_policy = [dir](const PolicyRecord& r) {
      write_policies(dir + "/policies/learner-" + std::to_string(r.learner) + ".json", {r});
    };
  }
  return ro;
}

std::string shard_dir(const std::string& out_dir, ShardSpec s) {
  if (s.count <= 1) return out_dir;
  return out_dir + "/shard-" + std::to_string(s.index) + "-of-" + std::to_string(s.count);
}

// Where learner i's per-hit trace goes ("" for none).
std::string trace_path_of(const SweepConfig& c, const RunOptions& o, int learner) {
  if (!o.trace_file.empty()) return learner == 0 ? o.trace_file : std::string();
  if (o.trace_dir.empty() || std::find(c.traces.begin(), c.traces.end(), learner) == c.traces.end()) return {};
  return o.trace_dir + "/learner-" + std::to_string(learner) + ".csv";
}

void run_learners(const SweepConfig& c, const std::vector<int>& learners, const RunOptions& o, const RowCallback& on_row) {
  check_learnable(c);
  // One train_parallel call per integrator (a worker's integrator serves one kind); within it,
  // learners of different shapes never share a batch.
  const std::map<std::string, int> shape_id = shape_ids(c);
  if (o.trace_file.empty() && !o.trace_dir.empty() && !c.traces.empty()) make_dirs(o.trace_dir, "output.traces");

  for (const std::vector<int>& idx : training_order(c, learners)) {
    const IntegratorSpec& spec = c.points[static_cast<std::size_t>(c.point_of(idx.front()))].integrator;
    const IntegratorFactory factory = make_integrator_factory(spec);
    const std::map<int, double> ceilings = search_ceilings(c, idx, factory, o);
    if (o.cancel && o.cancel->load()) return;
    LearnerSource src;
    src.count = static_cast<int>(idx.size());
    src.problem = [&](int j) {
      const int i = idx[static_cast<std::size_t>(j)];
      return c.points[static_cast<std::size_t>(c.point_of(i))].make_problem(c.seed_of(i));
    };
    src.params = [&](int j) { return c.points[static_cast<std::size_t>(c.point_of(idx[static_cast<std::size_t>(j)]))].params; };
    src.seed = [&](int j) { return c.seed_of(idx[static_cast<std::size_t>(j)]); };
    src.group = [&](int j) {
      return shape_id.at(c.points[static_cast<std::size_t>(c.point_of(idx[static_cast<std::size_t>(j)]))].shape_key);
    };
    ParallelOptions po;
    po.threads = o.threads;
    po.chunk_lanes = o.batch > 0 ? o.batch : c.batch;
    po.cancel = o.cancel;
    if (o.snapshots) {
      auto learners_of = [&idx](int lo, int hi) { return std::vector<int>(idx.begin() + lo, idx.begin() + hi); };
      po.save = [&o, learners_of](int lo, int hi, const LearnerBatch& b) { o.snapshots->save(learners_of(lo, hi), b); };
      po.restore = [&o, learners_of](int lo, int hi, LearnerBatch& b) { return o.snapshots->restore(learners_of(lo, hi), b); };
      po.snapshot_interval_s = o.snapshot_interval_s;
    }
    po.snapshot_now = o.snapshot_now;  // without a store it only stops the running batches
    po.hits = o.hits;
    std::map<int, std::unique_ptr<CsvTrace>> traces;  // by position j
    for (std::size_t j = 0; j < idx.size(); ++j)
      if (const std::string path = trace_path_of(c, o, idx[j]); !path.empty())
        traces.emplace(static_cast<int>(j), std::make_unique<CsvTrace>(path, 0, o.trace_culprit));
    if (!traces.empty())
      po.trace_for = [&](int j) -> TraceSink* {
        auto it = traces.find(j);
        return it == traces.end() ? nullptr : it->second.get();
      };
    else if (o.trace_sink)
      po.trace_for = [&](int j) { return o.trace_sink(idx[static_cast<std::size_t>(j)]); };
    std::map<int, Policy> policies;  // by position j, from on_policy until its row
    if (o.on_policy)
      po.on_policy = [&](int j, const LearnerBatch& b, int lane) { policies[j] = policy_of(b, lane); };
    po.on_chunk = [&](int lo, int hi, const LaneResult* res, long restored_hits) {
      for (int j = lo; j < hi; ++j) {
        const int i = idx[static_cast<std::size_t>(j)];
        const SweepPoint& p = c.points[static_cast<std::size_t>(c.point_of(i))];
        LaneResult r = res[j - lo];
        set_percentages(r, p.system->references());
        if (auto it = ceilings.find(i); it != ceilings.end()) set_ceiling(r, it->second);
        if (auto it = policies.find(j); it != policies.end()) {
          o.on_policy(PolicyRecord{i, r.seed, std::string(p.system->name()), r.greedy_rate, p.resolved, std::move(it->second)});
          policies.erase(it);
        }
        on_row(i, format_result_row(i, c.point_of(i), c.trial_of(i), p.coords, r, c.wall_time), r);
        auto t = traces.find(j);  // on_chunk calls are serialised: no lock needed
        if (t != traces.end()) t->second->close();
      }
      if (o.after_batch) o.after_batch(restored_hits);
    };
    train_parallel(src, factory, po);
    if (o.cancel && o.cancel->load()) return;
  }
}

SweepWriter::SweepWriter(const SweepConfig& c, const SweepOptions& o, const std::string& dir, int total)
    : config_(c), options_(o), dir_(dir), header_(results_header(c.coord_names, c.wall_time)),
      started_(utc_now()), total_(total) {
  make_dirs(dir_, "--out");
  const std::string res = results_path(), man = dir_ + "/manifest.json";
  const bool have_results = ::access(res.c_str(), F_OK) == 0;
  if (!o.resume) {
    if (have_results)
      throw ValidationError("--out", "'" + res + "' already exists (add --resume to continue that sweep, or choose "
                                     "another --out)");
  } else if (have_results) {
    const nlohmann::json m = read_json(man);
    const auto hash = json_get<std::string>(m, "config_hash", man);
    if (hash != c.config_hash)
      throw ValidationError("--resume", "'" + dir_ + "' holds a sweep of another configuration (config hash " + hash +
                                            ", this one " + c.config_hash + ")");
    const auto& sh = m.at("shard");
    if (json_get<int>(sh, "index", man) != o.shard.index || json_get<int>(sh, "count", man) != o.shard.count)
      throw ValidationError("--resume", "'" + dir_ + "' holds another shard");
    ResultsTable t = read_results(res, header_, c.learner_count(), false);
    const std::vector<int> mine = shard_learners(c, o.shard);
    const std::set<int> mine_set(mine.begin(), mine.end());
    for (auto& [i, row] : t.rows) {
      if (!mine_set.count(i))
        throw ValidationError(res, "learner " + std::to_string(i) + " does not belong to shard " +
                                       std::to_string(o.shard.index) + "/" + std::to_string(o.shard.count));
      // The row must be this learner's: its seed is a function of the config and the index.
      const LaneResult r = parse_result_row(split_csv_line(row.substr(0, row.size() - 1)), c.coord_names.size(), c.wall_time);
      if (r.seed != c.seed_of(i))
        throw ValidationError(res, "learner " + std::to_string(i) + " has seed " + std::to_string(r.seed) + ", expected " +
                                       std::to_string(c.seed_of(i)) + " (rows of another configuration?)");
      if (r.failed()) ++failed_;
      if (r.periodic) ++periodic_;
    }
    rows_ = std::move(t.rows);
    resumed_ = static_cast<int>(rows_.size());
    if (m.contains("started")) started_ = m["started"].get<std::string>();
  }
  flush("running");
}

void SweepWriter::add(int learner, const std::string& row, const LaneResult& r) {
  rows_[learner] = row;
  if (r.failed()) ++failed_;
  if (r.periodic) ++periodic_;
  updates += r.learning_hits;
}

SweepProgress SweepWriter::progress(double elapsed_s) const {
  SweepProgress p;
  p.done = rows();
  p.total = total_;
  p.resumed = resumed_;
  p.updates = updates;
  p.elapsed_s = elapsed_s;
  return p;
}

bool SweepWriter::flush_if_due() {
  if (now_s() - last_flush_ < options_.flush_interval_s) return false;
  flush("running");
  return true;
}

void SweepWriter::flush(const char* status) {
  nlohmann::json m;
  m["tool"] = "hybridlearn";
  m["version"] = HYBRIDLEARN_VERSION;
  m["git_commit"] = HYBRIDLEARN_GIT_COMMIT;
  m["config_file"] = config_.file;
  m["config_hash"] = config_.config_hash;
  m["config"] = nlohmann::json::parse(config_.canonical_json);
  m["results_header"] = header_;
  m["learners_total"] = config_.learner_count();
  m["shard"] = {{"index", options_.shard.index}, {"count", options_.shard.count}};
  m["learners_in_shard"] = total_;
  m["machine"] = machine_json();
  m["simd_target"] = std::string(to_string(active_simd_target()));
  m["simd"] = simd_summary();
  m["threads"] = options_.threads > 0 ? options_.threads : static_cast<int>(std::thread::hardware_concurrency());
  m["batch"] = options_.batch > 0 ? options_.batch : config_.batch;
  if (options_.mpi_ranks > 0) m["mpi_ranks"] = options_.mpi_ranks;
  m["command"] = options_.command_line;
  m["started"] = started_;
  m["updated"] = utc_now();
  if (std::string(status) != "running") m["finished"] = m["updated"];
  m["status"] = status;
  m["totals"] = {{"done", rows_.size()}, {"resumed", resumed_}, {"failed", failed_}, {"periodic", periodic_},
                 {"updates_this_run", updates}};
  // The manifest first: a results.csv never exists without the manifest that says whose it is.
  write_file_atomic(dir_ + "/manifest.json", m.dump(2) + "\n");
  std::string out = header_ + "\n";
  for (const auto& [i, row] : rows_) out += row;
  write_file_atomic(results_path(), out);
  last_flush_ = now_s();
}

SweepSummary run_sweep(const SweepConfig& c, const SweepOptions& o) {
  const double t0 = now_s();
  const std::string dir = shard_dir(o.out_dir, o.shard);
  const std::vector<int> mine = shard_learners(c, o.shard);
  SweepWriter w(c, o, dir, static_cast<int>(mine.size()));
  std::vector<int> todo;
  for (int i : mine)
    if (!w.has(i)) todo.push_back(i);

  SweepSummary s;
  s.dir = dir;
  s.total = static_cast<int>(mine.size());
  s.resumed = w.resumed();
  auto report = [&] {
    if (o.progress) o.progress(w.progress(now_s() - t0));
  };
  report();
  // Snapshots of batches whose learners results.csv already holds are stale (a kill came between
  // the two writes): deleted first. A snapshot is deleted only after the rows it covers are on disk.
  SnapshotStore snapshots(dir + "/snapshots", c.config_hash);
  const auto in_results = [&w](int i) { return w.has(i); };
  snapshots.prune(in_results);
  if (!todo.empty()) {
    RunOptions ro = sweep_run_options(c, o, dir, snapshots);
    ro.after_batch = [&](long restored_hits) {
      w.updates -= restored_hits;  // this call's updates: a resumed batch's restored hits were run before
      if (w.flush_if_due()) snapshots.prune(in_results);
    };
    run_learners(c, todo, ro, [&](int i, const std::string& row, const LaneResult& r) {
                   w.add(i, row, r);
                   ++s.ran;
                   report();
                 });
  }
  s.cancelled = o.cancel && o.cancel->load() && w.rows() < s.total;
  w.flush(s.cancelled ? "interrupted" : "complete");
  snapshots.prune(in_results);
  s.snapshots = snapshots.saves();
  s.snapshot_bytes = snapshots.bytes_last();
  s.failed = w.failed();
  s.periodic = w.periodic();
  s.updates = w.updates;
  s.wall_s = now_s() - t0;
  return s;
}

MergeSummary merge_sweeps(const std::vector<std::string>& dirs_in, const std::string& out_dir) {
  std::vector<std::string> dirs;
  for (const std::string& d : dirs_in) {
    std::vector<std::string> subs;
    std::error_code ec;
    if (fs::is_directory(d, ec))
      for (const auto& e : fs::directory_iterator(d, ec))
        if (e.is_directory() && e.path().filename().string().rfind("shard-", 0) == 0) subs.push_back(e.path().string());
    std::sort(subs.begin(), subs.end());
    if (subs.empty()) dirs.push_back(d);
    else dirs.insert(dirs.end(), subs.begin(), subs.end());
  }
  if (dirs.empty()) throw ValidationError("merge", "no shard directories given");
  MergeSummary ms;
  nlohmann::json first;
  std::string hash, header;
  int total = 0, count = 0;
  std::set<int> shard_seen;
  std::map<int, std::string> rows;
  nlohmann::json sources = nlohmann::json::array();
  std::set<std::string> simd;  // shards on CPUs of different SIMD targets: say so (rows may differ)
  for (const std::string& d : dirs) {
    const std::string man = d + "/manifest.json";
    const nlohmann::json m = read_json(man);
    if (m.contains("simd_target") && m["simd_target"].is_string()) simd.insert(m["simd_target"].get<std::string>());
    const auto h = json_get<std::string>(m, "config_hash", man);
    const auto hd = json_get<std::string>(m, "results_header", man);
    const int lt = json_get<int>(m, "learners_total", man);
    const nlohmann::json sh = m.contains("shard") ? m["shard"] : nlohmann::json();
    const int si = json_get<int>(sh, "index", man), sc = json_get<int>(sh, "count", man);
    if (sources.empty()) {
      first = m;
      hash = h;
      header = hd;
      total = lt;
      count = sc;
    } else {
      if (h != hash)
        throw ValidationError(d, "is a shard of another configuration (config hash " + h + ", the first shard's " + hash + ")");
      if (sc != count)
        throw ValidationError(d, "was cut into " + std::to_string(sc) + " shards, the first into " + std::to_string(count));
    }
    if (json_get<std::string>(m, "status", man) != "complete")
      throw ValidationError(d, "is not complete (status '" + m["status"].get<std::string>() + "'; finish it with --resume)");
    if (!shard_seen.insert(si).second) throw ValidationError(d, "shard " + std::to_string(si) + " given twice");
    ResultsTable t = read_results(d + "/results.csv", header, total, false);
    for (auto& [i, row] : t.rows) {
      if (sc > 0 && i % sc != si)
        throw ValidationError(d + "/results.csv", "learner " + std::to_string(i) + " does not belong to shard " +
                                                      std::to_string(si) + "/" + std::to_string(sc));
      if (!rows.emplace(i, row).second) throw ValidationError(d, "learner " + std::to_string(i) + " appears in two shards");
    }
    sources.push_back(d);
    ++ms.shards;
  }
  if (static_cast<int>(shard_seen.size()) != count) {
    std::string missing;
    for (int i = 0; i < count; ++i)
      if (!shard_seen.count(i)) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
    throw ValidationError("merge", "shards missing: " + missing + " (of " + std::to_string(count) + ")");
  }
  if (static_cast<int>(rows.size()) != total)
    throw ValidationError("merge", std::to_string(total - static_cast<int>(rows.size())) + " learners missing");
  make_dirs(out_dir, "--out");
  std::string out = header + "\n";
  for (const auto& [i, row] : rows) out += row;
  ms.results_path = out_dir + "/results.csv";
  ms.learners = static_cast<int>(rows.size());
  write_file_atomic(ms.results_path, out);
  nlohmann::json m = first;
  m["shard"] = {{"index", 0}, {"count", 1}};
  m["learners_in_shard"] = total;
  m["merged_from"] = sources;
  if (simd.size() > 1) {
    std::string all;
    for (const auto& t : simd) all += (all.empty() ? "" : ", ") + t;
    m["simd_target"] = "mixed: " + all;
  }
  m["updated"] = utc_now();
  m["status"] = "complete";
  m.erase("totals");
  write_file_atomic(out_dir + "/manifest.json", m.dump(2) + "\n");
  return ms;
}

}  // namespace hybridlearn
