// `study bench`: times the paper scene; the figure the LAMMPS comparison divides by.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <sstream>

#include "cli_util.h"
#include "lammps_data.h"
#include "presets.h"
#include "scene.h"
#include "simulation.h"
#include "version.h"

namespace po = boost::program_options;

namespace segwave {

namespace {

// "--alternate 1,2" or "1 2": two or more distinct thread counts, each >= 1.
std::vector<int> parse_thread_list(const std::string& text) {
  std::string spaced = text;
  std::replace(spaced.begin(), spaced.end(), ',', ' ');
  std::istringstream in(spaced);
  std::vector<int> out;
  std::string word;
  const std::string what = "--alternate = \"" + text + "\": ";
  while (in >> word) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(word, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != word.size() || v < 1)
      throw UsageError(what + "\"" + word + "\" is not a thread count; allowed: integers >= 1, e.g. \"1,2\"");
    if (std::find(out.begin(), out.end(), v) != out.end())
      throw UsageError(what + "thread count " + word + " appears twice; each count once");
    out.push_back(v);
  }
  if (out.size() < 2) throw UsageError(what + "give two or more thread counts, e.g. \"1,2\"");
  return out;
}

double median_of(std::vector<double> xs) {
  std::sort(xs.begin(), xs.end());
  const std::size_t k = xs.size();
  return k == 0 ? 0.0 : (k % 2 ? xs[k / 2] : 0.5 * (xs[k / 2 - 1] + xs[k / 2]));
}

// `--alternate`: the timed steps in rounds of one block per thread count, the order reversed
// every other round (A B, B A, ...), so that a host whose speed drifts slows every count alike.
// The state is that of any one count (the engine's bits do not depend on the thread count, not
// even when it changes between calls), so its state_hash equals that of a plain run.
int report_alternating(Simulation& sim, const std::vector<int>& counts, int64_t steps, int64_t block, int64_t warmup,
                       double setup_s, const std::string& format) {
  const std::size_t nc = counts.size();
  const int64_t rounds = steps / (block * static_cast<int64_t>(nc));
  const int64_t builds0 = sim.state().neighbor_builds;
  const int64_t contacts0 = sim.last_stats().pair_contacts_total;
  std::vector<double> seconds(nc, 0.0);
  std::vector<std::vector<double>> round_speedup(nc);  // per round: count c's speed over the first count's
  for (int64_t r = 0; r < rounds; ++r) {
    std::vector<double> took(nc, 0.0);
    for (std::size_t q = 0; q < nc; ++q) {
      const std::size_t c = r % 2 == 0 ? q : nc - 1 - q;
      sim.set_threads(counts[c]);
      const auto t0 = std::chrono::steady_clock::now();
      sim.run(block);
      took[c] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      seconds[c] += took[c];
    }
    for (std::size_t c = 0; c < nc; ++c) round_speedup[c].push_back(took[0] / took[c]);
  }
  const SimulationState& s = sim.state();
  const double n = static_cast<double>(s.size());
  const int64_t per_count = rounds * block;
  const double cpp = 2.0 * static_cast<double>(sim.last_stats().pair_contacts_total - contacts0) /
                     static_cast<double>(steps) / n;
  const int64_t rebuilds = s.neighbor_builds - builds0;
  const std::string hash = hex64(state_hash(s));
  double total = 0.0;
  for (double x : seconds) total += x;
  const auto pss = [&](std::size_t c) { return n * static_cast<double>(per_count) / seconds[c]; };
  if (format == "json") {
    std::printf("{\"particles\": %zu, \"steps\": %lld, \"block_steps\": %lld, \"rounds\": %lld, \"threads_list\": [",
                s.size(), static_cast<long long>(steps), static_cast<long long>(block), static_cast<long long>(rounds));
    for (std::size_t c = 0; c < nc; ++c) std::printf("%s%d", c ? ", " : "", counts[c]);
    std::printf("], \"seconds\": %.6f, \"by_threads\": [", total);
    for (std::size_t c = 0; c < nc; ++c) {
      std::printf("%s{\"threads\": %d, \"steps\": %lld, \"seconds\": %.6f, \"particle_steps_per_s\": %.1f, "
                  "\"speedup\": %.4f, \"speedup_round_median\": %.4f, \"speedup_per_round\": [",
                  c ? ", " : "", counts[c], static_cast<long long>(per_count), seconds[c], pss(c), pss(c) / pss(0),
                  median_of(round_speedup[c]));
      for (std::size_t r = 0; r < round_speedup[c].size(); ++r) std::printf("%s%.4f", r ? ", " : "", round_speedup[c][r]);
      std::printf("]}");
    }
    std::printf("], \"contacts_per_particle\": %.4f, \"neighbor_rebuilds\": %lld, \"dt\": %.9g, \"warmup_steps\": %lld, "
                "\"setup_seconds\": %.3f, \"state_hash\": \"%s\", \"version\": \"%s\", \"git_commit\": \"%s\", "
                "\"simd\": \"%s\"}\n",
                cpp, static_cast<long long>(rebuilds), sim.constants().dt, static_cast<long long>(warmup), setup_s,
                hash.c_str(), engine_version(), engine_git_commit(), sim.simd_kernel());
  } else {
    std::printf("particles            %zu (pair kernel %s)\n", s.size(), sim.simd_kernel());
    std::printf("dt                   %.4g s\n", sim.constants().dt);
    std::printf("timed steps          %lld in %lld rounds of %zu blocks of %lld steps (after %lld warm-up steps; "
                "setup %.1f s)\n",
                static_cast<long long>(steps), static_cast<long long>(rounds), nc, static_cast<long long>(block),
                static_cast<long long>(warmup), setup_s);
    std::printf("threads  seconds  particle-steps / s  speed-up  median per round\n");
    for (std::size_t c = 0; c < nc; ++c)
      std::printf("%7d  %7.3f  %18.3g  %7.3fx  %7.3fx\n", counts[c], seconds[c], pss(c), pss(c) / pss(0),
                  median_of(round_speedup[c]));
    std::printf("contacts / particle  %.3f\n", cpp);
    std::printf("neighbour rebuilds   %lld\n", static_cast<long long>(rebuilds));
    std::printf("state_hash           %s\n", hash.c_str());
  }
  return 0;
}

}  // namespace

int cmd_bench(const std::vector<std::string>& args) {
  double ratio = 0.5, dt = 0.0, omega = 1.5, skin = 0.0;
  int64_t steps = 20000, warmup = 2000;
  int threads = 0;
  int64_t block = 1000;
  std::string format = "table", initial, preset = "paper", alternate;
  po::options_description desc("bench options");
  desc.add_options()
      ("ratio", po::value(&ratio)->default_value(ratio), "density ratio small / large (ignored with --initial)")
      ("steps", po::value(&steps)->default_value(steps), "timed steps")
      ("warmup", po::value(&warmup)->default_value(warmup), "rotating steps before timing")
      ("threads", po::value(&threads)->default_value(threads), "OpenMP threads (0 = default)")
      ("dt", po::value(&dt)->default_value(dt), "time step [s] (0 = t_c,min / 20)")
      ("skin", po::value(&skin)->default_value(skin), "Verlet skin [m] (0 = 0.1 * smallest diameter)")
      ("omega", po::value(&omega)->default_value(omega), "drum rotation rate [rad/s]")
      ("preset", po::value(&preset)->default_value(preset), "scene: paper | demo")
      ("initial", po::value(&initial), "start from this LAMMPS data file (atom_style sphere) instead of settling")
      ("alternate", po::value(&alternate),
       "time one run in blocks of --block steps with these thread counts in turn (e.g. 1,2; "
       "order reversed every round), and report each count's speed and the speed-ups")
      ("block", po::value(&block)->default_value(block), "steps per block with --alternate")
      ("format", po::value(&format)->default_value(format), "table | json");
  po::variables_map vm;
  if (!parse_options("bench", args, desc, vm)) return 0;
  if (format != "table" && format != "json") throw UsageError("--format = \"" + format + "\": allowed: table, json");
  if (steps <= 0) throw UsageError("--steps = " + std::to_string(steps) + ": must be > 0");
  if (warmup < 0) throw UsageError("--warmup = " + std::to_string(warmup) + ": must be >= 0");
  if (threads < 0) throw UsageError("--threads = " + std::to_string(threads) + ": must be >= 0");
  std::vector<int> counts;
  if (vm.count("alternate")) {
    if (!vm["threads"].defaulted())
      throw UsageError("--threads = " + std::to_string(threads) + " and --alternate = \"" + alternate +
                       "\": give one of them");
    counts = parse_thread_list(alternate);
    if (block <= 0) throw UsageError("--block = " + std::to_string(block) + ": must be > 0");
    const int64_t round = block * static_cast<int64_t>(counts.size());
    if (steps % round != 0)
      throw UsageError("--steps = " + std::to_string(steps) + ": with --alternate = \"" + alternate + "\" and --block = " +
                       std::to_string(block) + " it must be a multiple of " + std::to_string(round) +
                       " (whole rounds, the same steps for every count)");
    threads = counts.front();
  } else if (!vm["block"].defaulted()) {
    throw UsageError("--block = " + std::to_string(block) + ": only with --alternate");
  }

  SimulationParams p = preset_params(preset, ratio);
  p.numerics.dt = dt;
  p.numerics.threads = threads;
  p.drum.omega = omega;
  p.numerics.skin = skin;
  const auto t_setup = std::chrono::steady_clock::now();
  Simulation sim = initial.empty() ? build_scene(p) : Simulation(read_lammps_data(initial, p));
  sim.run(warmup);
  const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_setup).count();

  const int64_t builds0 = sim.state().neighbor_builds;
  const StepTimings timings0 = sim.timings();
  const int64_t contacts0 = sim.last_stats().pair_contacts_total;
  if (!counts.empty()) return report_alternating(sim, counts, steps, block, warmup, setup_s, format);
  const auto t0 = std::chrono::steady_clock::now();
  sim.run(steps);
  const int64_t contact_sum = sim.last_stats().pair_contacts_total - contacts0;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const SimulationState& s = sim.state();
  const double n = static_cast<double>(s.size());
  const double pss = n * static_cast<double>(steps) / seconds;
  // Contacts per particle counted as LAMMPS's contact/atom does: each pair for both partners.
  const double cpp = 2.0 * static_cast<double>(contact_sum) / static_cast<double>(steps) / n;
  const int64_t rebuilds = s.neighbor_builds - builds0;
  const int used_threads = threads > 0 ? threads : omp_get_max_threads();
  const std::string hash = hex64(state_hash(s));
  const StepTimings& tm = sim.timings();
  const double per_step = 1e3 / static_cast<double>(steps);  // seconds -> ms per step
  const double ms_integrate = (tm.integrate - timings0.integrate) * per_step;
  const double ms_pairs = (tm.pairs - timings0.pairs) * per_step;
  const double ms_gather = (tm.gather - timings0.gather) * per_step;
  const double ms_rebuild = (tm.rebuild - timings0.rebuild) * per_step;
  if (format == "json") {
    std::printf(
        "{\"particles\": %zu, \"steps\": %lld, \"threads\": %d, \"seconds\": %.6f, \"particle_steps_per_s\": %.1f, "
        "\"ms_per_step\": %.6f, \"contacts_per_particle\": %.4f, \"neighbor_rebuilds\": %lld, \"dt\": %.9g, "
        "\"warmup_steps\": %lld, \"setup_seconds\": %.3f, \"state_hash\": \"%s\", \"version\": \"%s\", "
        "\"git_commit\": \"%s\", \"simd\": \"%s\", \"ms_per_step_parts\": {\"integrate\": %.4f, \"pairs\": %.4f, \"gather\": %.4f, "
        "\"rebuild\": %.4f}}\n",
        s.size(), static_cast<long long>(steps), used_threads, seconds, pss, 1e3 * seconds / steps, cpp,
        static_cast<long long>(rebuilds), sim.constants().dt, static_cast<long long>(warmup), setup_s, hash.c_str(),
        engine_version(), engine_git_commit(), sim.simd_kernel(), ms_integrate, ms_pairs, ms_gather, ms_rebuild);
  } else {
    std::printf("particles            %zu\n", s.size());
    std::printf("threads              %d (pair kernel %s)\n", used_threads, sim.simd_kernel());
    std::printf("dt                   %.4g s\n", sim.constants().dt);
    std::printf("timed steps          %lld (after %lld warm-up steps; setup %.1f s)\n", static_cast<long long>(steps),
                static_cast<long long>(warmup), setup_s);
    std::printf("seconds              %.3f\n", seconds);
    std::printf("particle-steps / s   %.3g\n", pss);
    std::printf("ms / step            %.4f\n", 1e3 * seconds / steps);
    std::printf("contacts / particle  %.3f\n", cpp);
    std::printf("neighbour rebuilds   %lld\n", static_cast<long long>(rebuilds));
    std::printf("list slots/particle  %.3f\n", static_cast<double>(sim.neighbors().slots()) / n);
    std::printf("ms / step by part    integrate %.3f, pairs %.3f, gather+walls %.3f, rebuild %.3f\n", ms_integrate,
                ms_pairs, ms_gather, ms_rebuild);
    std::printf("state_hash           %s\n", hash.c_str());
  }
  return 0;
}

}  // namespace segwave
