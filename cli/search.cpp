#include "search.hpp"

#include <chrono>
#include <cstdio>
#include <fstream>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn::cli {
namespace {

std::string table_text(const PolicyCandidate& c) {
  std::string s;
  for (std::size_t i = 0; i < c.table.size(); ++i) {
    if (i) s += ' ';
    s += std::to_string(c.table[i] + 1);
  }
  return s;
}

std::string offsets_text(const PolicyCandidate& c) {
  std::string s;
  char buf[40];
  for (std::size_t i = 0; i < c.offsets.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.17g", i ? " " : "", c.offsets[i]);
    s += buf;
  }
  return s;
}

}  // namespace

void add_search_options(CLI::App& sub, SearchCliOptions& o) {
  add_problem_options(sub, o.problem);
  std::vector<KeySpec> keys;
  for (const KeySpec& k : search_key_specs())
    if (k.name != "ceiling") keys.push_back(k);  // what this command does
  o.problem.flags.add(sub, "search", keys);
  sub.add_option("--out", o.out, "Write one CSV row per trial (ceiling, budget, the best table and offsets)");
}

int run_search(const SearchCliOptions& o) {
  const SweepConfig c = train_config(o.problem);
  const SweepPoint& pt = c.points[0];
  SearchOptions s = pt.search;
  s.threads = o.problem.threads;
  const IntegratorFactory factory = make_integrator_factory(pt.integrator);
  std::ofstream out;
  if (!o.out.empty()) {
    out.open(o.out, std::ios::binary);
    if (!out) throw ValidationError("--out", "cannot write '" + o.out + "'");
    out << "trial,seed,ceiling,fitness,population,generations,evaluations,hits,wall_s,table,offsets\n";
  }
  std::printf("hybridlearn search: system=%s %s integrator=%s, %d x %d candidates, finalists over %ld hits\n",
              to_string(pt.settings.at("system.name").value).c_str(), pt.summary.c_str(), pt.integrator.name.c_str(),
              s.generations, s.population, s.final_eval_hits);
  for (int i = 0; i < c.trials; ++i) {
    const std::uint64_t seed = c.seed_of(i);
    const auto t0 = std::chrono::steady_clock::now();
    const SearchResult r = search_policy(pt.make_problem(seed), pt.params, factory, s, seed);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("trial %d (seed %llu): ceiling %.4f (fitness %.4f; generation bests %.4f -> %.4f), %ld evaluations, "
                "%ld hits, %.1f s\n",
                i + 1, static_cast<unsigned long long>(seed), r.ceiling, r.best.fitness, r.generation_best.front(),
                r.generation_best.back(), r.evaluations, r.hits, wall);
    std::fflush(stdout);
    if (out.is_open()) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%d,%llu,%.17g,%.17g,%d,%d,%ld,%ld,%.3f,", i, static_cast<unsigned long long>(seed),
                    r.ceiling, r.best.fitness, s.population, s.generations, r.evaluations, r.hits, wall);
      out << buf << '"' << table_text(r.best) << "\",\"" << offsets_text(r.best) << "\"\n" << std::flush;
      if (!out) throw ValidationError("--out", "cannot write '" + o.out + "'");
    }
  }
  return 0;
}

}  // namespace hybridlearn::cli
