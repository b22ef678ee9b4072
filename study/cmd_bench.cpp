// `study bench`: times the paper scene; the figure the LAMMPS comparison divides by.
#include <omp.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "cli_util.h"
#include "observations.h"
#include "lammps_data.h"
#include "presets.h"
#include "scene.h"
#include "simulation.h"
#include "version.h"

namespace po = boost::program_options;

namespace segwave {

namespace {

// This process's resident memory now [bytes]: VmRSS of /proc/self/status (0 where unreadable).
int64_t resident_bytes() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return 1024 * std::stoll(line.substr(6));
  return 0;
}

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

// The CPUs this process may run on (its affinity mask), ascending.
std::vector<int> allowed_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof set, &set) != 0) return {};
  std::vector<int> out;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) out.push_back(c);
  return out;
}

// Binds the calling thread to one CPU for its lifetime, then restores its mask (cpu < 0: no-op).
// Only one-thread blocks are bound: OpenMP's workers, started in the unbound blocks, inherit
// the whole mask.
class PinnedTo {
 public:
  explicit PinnedTo(int cpu) : active_(cpu >= 0) {
    if (!active_) return;
    pthread_getaffinity_np(pthread_self(), sizeof saved_, &saved_);
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpu, &one);
    if (pthread_setaffinity_np(pthread_self(), sizeof one, &one) != 0)
      throw std::runtime_error("study bench: cannot bind the thread to CPU " + std::to_string(cpu));
  }
  ~PinnedTo() {
    if (active_) pthread_setaffinity_np(pthread_self(), sizeof saved_, &saved_);
  }
  PinnedTo(const PinnedTo&) = delete;
  PinnedTo& operator=(const PinnedTo&) = delete;

 private:
  bool active_;
  cpu_set_t saved_;
};

// One kind of block of an alternating run: a thread count, and for --per-cpu one-thread blocks
// the CPU they are bound to (-1: not bound).
struct BlockKind {
  int threads;
  int cpu;
};

std::vector<BlockKind> block_kinds(const std::vector<int>& counts, bool per_cpu) {
  std::vector<BlockKind> kinds;
  for (int t : counts) {
    if (per_cpu && t == 1) {
      for (int cpu : allowed_cpus()) kinds.push_back({1, cpu});
    } else {
      kinds.push_back({t, -1});
    }
  }
  return kinds;
}

void run_block(Simulation& sim, const BlockKind& kind, int64_t steps) {
  sim.set_threads(kind.threads);
  const PinnedTo pin(kind.cpu);
  sim.run(steps);
}

// `--alternate`: the timed steps in rounds of one block per kind, the order reversed every
// other round (A B, B A, ...), so that a host whose speed drifts slows every count alike. A
// count's speed is its particles x steps over the seconds of its blocks; with --per-cpu, the
// one-thread speed is the mean of the speeds bound to each CPU (on a host whose cores run at
// different speeds, a one-thread run measures whichever core it lands on). The state is that
// of any one count (the engine's bits do not depend on the thread count, not even when it
// changes between calls), so its state_hash equals that of a plain run.
int report_alternating(Simulation& sim, const std::vector<int>& counts, const std::vector<BlockKind>& kinds,
                       int64_t steps, int64_t block, int64_t warmup, double setup_s, const std::string& format,
                       int64_t rss_before) {
  const std::size_t nk = kinds.size(), nc = counts.size();
  const int64_t rounds = steps / (block * static_cast<int64_t>(nk));
  const int64_t builds0 = sim.state().neighbor_builds;
  const int64_t contacts0 = sim.last_stats().pair_contacts_total;
  const double n = static_cast<double>(sim.state().size());
  std::vector<double> seconds(nk, 0.0);
  std::vector<std::vector<std::size_t>> kinds_of(nc);  // the kinds of each count
  for (std::size_t c = 0; c < nc; ++c)
    for (std::size_t k = 0; k < nk; ++k)
      if (kinds[k].threads == counts[c]) kinds_of[c].push_back(k);
  // Speed of count c from per-kind seconds of `steps_each` steps: the mean over its kinds.
  const auto count_speed = [&](std::size_t c, const std::vector<double>& secs, int64_t steps_each) {
    double sum = 0.0;
    for (std::size_t k : kinds_of[c]) sum += n * static_cast<double>(steps_each) / secs[k];
    return sum / static_cast<double>(kinds_of[c].size());
  };
  std::vector<std::vector<double>> round_speedup(nc);  // per round: count c's speed over the first count's
  for (int64_t r = 0; r < rounds; ++r) {
    std::vector<double> took(nk, 0.0);
    for (std::size_t q = 0; q < nk; ++q) {
      const std::size_t k = r % 2 == 0 ? q : nk - 1 - q;
      const auto t0 = std::chrono::steady_clock::now();
      run_block(sim, kinds[k], block);
      took[k] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      seconds[k] += took[k];
    }
    for (std::size_t c = 0; c < nc; ++c)
      round_speedup[c].push_back(count_speed(c, took, block) / count_speed(0, took, block));
  }
  const SimulationState& s = sim.state();
  const int64_t per_kind = rounds * block;
  const double cpp = 2.0 * static_cast<double>(sim.last_stats().pair_contacts_total - contacts0) /
                     static_cast<double>(steps) / n;
  const int64_t rebuilds = s.neighbor_builds - builds0;
  const std::string hash = hex64(state_hash(s));
  const double bytes_per_particle = static_cast<double>(resident_bytes() - rss_before) / n;
  double total = 0.0;
  for (double x : seconds) total += x;
  const auto pss = [&](std::size_t c) { return count_speed(c, seconds, per_kind); };
  const auto kind_pss = [&](std::size_t k) { return n * static_cast<double>(per_kind) / seconds[k]; };
  const auto steps_of = [&](std::size_t c) { return per_kind * static_cast<int64_t>(kinds_of[c].size()); };
  const auto seconds_of = [&](std::size_t c) {
    double m = 0.0;
    for (std::size_t k : kinds_of[c]) m += seconds[k];
    return m;
  };
  if (format == "json") {
    std::printf("{\"particles\": %zu, \"steps\": %lld, \"block_steps\": %lld, \"rounds\": %lld, \"threads_list\": [",
                s.size(), static_cast<long long>(steps), static_cast<long long>(block), static_cast<long long>(rounds));
    for (std::size_t c = 0; c < nc; ++c) std::printf("%s%d", c ? ", " : "", counts[c]);
    std::printf("], \"seconds\": %.6f, \"by_threads\": [", total);
    for (std::size_t c = 0; c < nc; ++c) {
      std::printf("%s{\"threads\": %d, \"steps\": %lld, \"seconds\": %.6f, \"particle_steps_per_s\": %.1f, "
                  "\"speedup\": %.4f, \"speedup_round_median\": %.4f, \"speedup_per_round\": [",
                  c ? ", " : "", counts[c], static_cast<long long>(steps_of(c)), seconds_of(c), pss(c), pss(c) / pss(0),
                  median_of(round_speedup[c]));
      for (std::size_t r = 0; r < round_speedup[c].size(); ++r) std::printf("%s%.4f", r ? ", " : "", round_speedup[c][r]);
      std::printf("]");
      bool first = true;
      for (std::size_t k : kinds_of[c]) {
        if (kinds[k].cpu < 0) continue;
        std::printf("%s{\"cpu\": %d, \"particle_steps_per_s\": %.1f}", first ? ", \"per_cpu\": [" : ", ", kinds[k].cpu,
                    kind_pss(k));
        first = false;
      }
      std::printf("%s}", first ? "" : "]");
    }
    std::printf("], \"contacts_per_particle\": %.4f, \"neighbor_rebuilds\": %lld, \"dt\": %.9g, \"warmup_steps\": %lld, "
                "\"setup_seconds\": %.3f, \"bytes_per_particle\": %.1f, \"state_hash\": \"%s\", \"version\": \"%s\", "
                "\"git_commit\": \"%s\", \"simd\": \"%s\"}\n",
                cpp, static_cast<long long>(rebuilds), sim.constants().dt, static_cast<long long>(warmup), setup_s,
                bytes_per_particle, hash.c_str(), engine_version(), engine_git_commit(), sim.simd_kernel());
  } else {
    std::printf("particles            %zu (pair kernel %s)\n", s.size(), sim.simd_kernel());
    std::printf("dt                   %.4g s\n", sim.constants().dt);
    std::printf("timed steps          %lld in %lld rounds of %zu blocks of %lld steps (after %lld warm-up steps; "
                "setup %.1f s)\n",
                static_cast<long long>(steps), static_cast<long long>(rounds), nk, static_cast<long long>(block),
                static_cast<long long>(warmup), setup_s);
    std::printf("threads  seconds  particle-steps / s  speed-up  median per round\n");
    for (std::size_t c = 0; c < nc; ++c) {
      std::printf("%7d  %7.3f  %18.3g  %7.3fx  %7.3fx\n", counts[c], seconds_of(c), pss(c), pss(c) / pss(0),
                  median_of(round_speedup[c]));
      for (std::size_t k : kinds_of[c])
        if (kinds[k].cpu >= 0)
          std::printf("         bound to CPU %d: %.3g particle-steps / s\n", kinds[k].cpu, kind_pss(k));
    }
    std::printf("contacts / particle  %.3f\n", cpp);
    std::printf("neighbour rebuilds   %lld\n", static_cast<long long>(rebuilds));
    std::printf("memory / particle    %.0f bytes (resident growth since start-up)\n", bytes_per_particle);
    std::printf("state_hash           %s\n", hash.c_str());
  }
  return 0;
}

// The bed of `s` (a drum of length L, caps at -L/2 and L/2) repeated along the axis into a drum
// of length factor * L: copy k shifted by k L, a particle kept where it lies wholly inside the
// new drum (so a factor below 1 cuts a slice off the low end). The copies meet where the caps
// were: particles that touched a cap now touch the next copy's, with overlaps no larger than
// the caps' (m g / k_n scale), so the long drum needs no settling of its own. Particle ids are
// renumbered in the new order; velocities and spins are copied.
SimulationState tile_bed(const SimulationState& s, double factor) {
  const double length = s.params.drum.length, new_length = factor * length;
  SimulationState out;
  out.params = s.params;
  out.params.drum.length = new_length;
  const int copies = static_cast<int>(std::ceil(factor));
  for (int k = 0; k < copies; ++k)
    for (std::size_t i = 0; i < s.size(); ++i) {
      // Distance from the low cap along the axis, in the bed and in the long drum.
      const double u = s.position[i].z() + 0.5 * length, at = u + k * length;
      const double r = s.radius[i];
      if (at + r > new_length + 1e-6 * r) continue;  // cut by the new high cap (the last, partial copy)
      Vec3 x = s.position[i];
      x.z() = at - 0.5 * new_length;
      out.id.push_back(static_cast<int32_t>(out.id.size()));
      out.species.push_back(s.species[i]);
      out.radius.push_back(r);
      out.position.push_back(x);
      out.velocity.push_back(s.velocity[i]);
      out.omega.push_back(s.omega[i]);
    }
  for (auto& w : out.wall_spring) w.assign(out.size(), Vec3::Zero());
  return out;
}

// `--variant "key=value,key=value"`: the parameters with these canonical keys (the parameter
// table, engine/param_table.cpp) set from their text as params.txt writes it, then validated.
SimulationParams with_overrides(const SimulationParams& p, const std::string& text) {
  SimulationParams q = p;
  std::istringstream items(text);
  std::string item;
  int n = 0;
  while (std::getline(items, item, ',')) {
    const std::size_t eq = item.find('=');
    const auto trim = [](std::string v) {
      v.erase(0, v.find_first_not_of(' '));
      v.erase(v.find_last_not_of(' ') + 1);
      return v;
    };
    const std::string key = trim(item.substr(0, eq)), value = eq == std::string::npos ? "" : trim(item.substr(eq + 1));
    if (eq == std::string::npos || key.empty() || value.empty())
      throw UsageError("--variant = \"" + text + "\": \"" + item + "\" is not key=value; allowed: canonical "
                       "parameter keys of engine/param_table.cpp, e.g. \"numerics.integrator=predictor_verlet\"");
    const ParamSpec* spec = find_param(key);
    if (!spec || !spec->in_text)
      throw UsageError("--variant = \"" + text + "\": unknown parameter \"" + key +
                       "\"; allowed: the canonical keys of engine/param_table.cpp (e.g. numerics.integrator, "
                       "contact.wall_friction, contact.rotation, contact.clip_attraction, numerics.skin)");
    try {
      set_param_text(*spec, q, value);
    } catch (const std::invalid_argument& e) {
      throw UsageError("--variant = \"" + text + "\": " + e.what());
    }
    ++n;
  }
  if (n == 0) throw UsageError("--variant = \"" + text + "\": empty; allowed: key=value[,key=value...]");
  try {
    validate(q);
  } catch (const ParamError& e) {
    throw UsageError("--variant = \"" + text + "\": " + e.what());
  }
  return q;
}

// `--variant`: the plain run and one run per variant, each from the same warmed-up state, timed
// in rounds of one block each (order reversed every other round, as --alternate does with
// thread counts), so that a drifting host slows every variant alike. Each variant's speed is
// its particles x steps over its own blocks' seconds; its cost is the base's speed over its own.
int report_variants(std::vector<Simulation>& sims, const std::vector<std::string>& labels, int64_t steps,
                    int64_t block, int64_t warmup, double setup_s, const std::string& format) {
  const std::size_t nv = sims.size();
  const int64_t rounds = steps / block;
  std::vector<double> seconds(nv, 0.0);
  std::vector<std::vector<double>> round_cost(nv);  // per round: base speed / variant speed
  std::vector<int64_t> contacts0(nv);
  for (std::size_t v = 0; v < nv; ++v) contacts0[v] = sims[v].last_stats().pair_contacts_total;
  for (int64_t r = 0; r < rounds; ++r) {
    std::vector<double> took(nv, 0.0);
    for (std::size_t q = 0; q < nv; ++q) {
      const std::size_t v = r % 2 == 0 ? q : nv - 1 - q;
      const auto t0 = std::chrono::steady_clock::now();
      sims[v].run(block);
      took[v] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      seconds[v] += took[v];
    }
    for (std::size_t v = 0; v < nv; ++v) round_cost[v].push_back(took[v] / took[0]);
  }
  const double n = static_cast<double>(sims[0].state().size());
  const auto pss = [&](std::size_t v) { return n * static_cast<double>(rounds * block) / seconds[v]; };
  const auto cpp = [&](std::size_t v) {
    return 2.0 * static_cast<double>(sims[v].last_stats().pair_contacts_total - contacts0[v]) /
           static_cast<double>(rounds * block) / n;
  };
  if (format == "json") {
    std::printf("{\"particles\": %zu, \"steps\": %lld, \"block_steps\": %lld, \"rounds\": %lld, \"warmup_steps\": %lld, "
                "\"setup_seconds\": %.3f, \"simd\": \"%s\", \"variants\": [",
                sims[0].state().size(), static_cast<long long>(rounds * block), static_cast<long long>(block),
                static_cast<long long>(rounds), static_cast<long long>(warmup), setup_s, sims[0].simd_kernel());
    for (std::size_t v = 0; v < nv; ++v)
      std::printf("%s{\"variant\": \"%s\", \"seconds\": %.6f, \"particle_steps_per_s\": %.1f, \"cost\": %.4f, "
                  "\"cost_round_median\": %.4f, \"contacts_per_particle\": %.4f, \"dt\": %.9g, \"state_hash\": \"%s\"}",
                  v ? ", " : "", labels[v].c_str(), seconds[v], pss(v), pss(0) / pss(v), median_of(round_cost[v]), cpp(v),
                  sims[v].constants().dt, hex64(state_hash(sims[v].state())).c_str());
    std::printf("], \"version\": \"%s\", \"git_commit\": \"%s\"}\n", engine_version(), engine_git_commit());
  } else {
    std::printf("particles            %zu (pair kernel %s)\n", sims[0].state().size(), sims[0].simd_kernel());
    std::printf("timed steps          %lld per variant in %lld rounds of %lld (after %lld warm-up steps; setup %.1f s)\n",
                static_cast<long long>(rounds * block), static_cast<long long>(rounds), static_cast<long long>(block),
                static_cast<long long>(warmup), setup_s);
    std::printf("%-48s %8s %18s %7s %8s %10s  %s\n", "variant", "seconds", "particle-steps / s", "cost", "median", "contacts",
                "state_hash");
    for (std::size_t v = 0; v < nv; ++v)
      std::printf("%-48s %8.3f %18.3g %6.3fx %7.3fx %10.3f  %s\n", labels[v].c_str(), seconds[v], pss(v), pss(0) / pss(v),
                  median_of(round_cost[v]), cpp(v), hex64(state_hash(sims[v].state())).c_str());
  }
  return 0;
}

}  // namespace

int cmd_bench(const std::vector<std::string>& args) {
  double ratio = 0.5, dt = 0.0, omega = 1.5, skin = 0.0;
  int64_t steps = 20000, warmup = 2000, samples = 0;
  int threads = 0;
  int64_t block = 1000;
  bool per_cpu = false;
  std::string format = "table", initial, preset = "paper", alternate;
  std::vector<std::string> variants;
  double length_scale = 1.0;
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
      ("per-cpu", po::bool_switch(&per_cpu),
       "with --alternate: one-thread blocks once bound to each CPU the process may use; the one-thread "
       "speed is their mean")
      ("samples", po::value(&samples)->default_value(samples),
       "after the timed steps, time this many observation samples (record_sample) and their share of a sample interval")
      ("variant", po::value(&variants)->composing(),
       "also time this variant of the run side by side, in alternating blocks of --block steps: canonical "
       "key=value pairs, comma-separated (e.g. numerics.integrator=predictor_verlet); repeatable")
      ("length-scale", po::value(&length_scale)->default_value(length_scale),
       "with --initial: repeat (or cut) the bed along the axis into a drum this many times as long "
       "(cost growth at N = 1e3 ... 1e6 from the 13,300-sphere reference bed)")
      ("format", po::value(&format)->default_value(format), "table | json");
  po::variables_map vm;
  if (!parse_options("bench", args, desc, vm)) return 0;
  if (format != "table" && format != "json") throw UsageError("--format = \"" + format + "\": allowed: table, json");
  if (steps <= 0) throw UsageError("--steps = " + std::to_string(steps) + ": must be > 0");
  if (warmup < 0) throw UsageError("--warmup = " + std::to_string(warmup) + ": must be >= 0");
  if (threads < 0) throw UsageError("--threads = " + std::to_string(threads) + ": must be >= 0");
  std::vector<int> counts;
  std::vector<BlockKind> kinds;
  if (vm.count("alternate")) {
    if (!vm["threads"].defaulted())
      throw UsageError("--threads = " + std::to_string(threads) + " and --alternate = \"" + alternate +
                       "\": give one of them");
    counts = parse_thread_list(alternate);
    if (per_cpu && std::find(counts.begin(), counts.end(), 1) == counts.end())
      throw UsageError("--per-cpu with --alternate = \"" + alternate + "\": the list must contain 1");
    kinds = block_kinds(counts, per_cpu);
    if (block <= 0) throw UsageError("--block = " + std::to_string(block) + ": must be > 0");
    const int64_t round = block * static_cast<int64_t>(kinds.size());
    if (steps % round != 0)
      throw UsageError("--steps = " + std::to_string(steps) + ": with --alternate = \"" + alternate + "\"" +
                       (per_cpu ? " --per-cpu (" + std::to_string(kinds.size()) + " blocks per round)" : std::string()) +
                       " and --block = " + std::to_string(block) + " it must be a multiple of " + std::to_string(round) +
                       " (whole rounds, the same steps for every block)");
    threads = counts.front();
    if (!variants.empty()) throw UsageError("--alternate and --variant: give one of them");
  } else if (!variants.empty()) {
    if (block <= 0) throw UsageError("--block = " + std::to_string(block) + ": must be > 0");
    if (steps % block != 0)
      throw UsageError("--steps = " + std::to_string(steps) + ": with --variant it must be a multiple of --block = " +
                       std::to_string(block) + " (whole rounds, the same steps for every variant)");
    if (per_cpu) throw UsageError("--per-cpu: only with --alternate");
  } else if (!vm["block"].defaulted() || per_cpu) {
    throw UsageError(per_cpu ? std::string("--per-cpu: only with --alternate")
                             : "--block = " + std::to_string(block) + ": only with --alternate or --variant");
  }

  if (samples < 0) throw UsageError("--samples = " + std::to_string(samples) + ": must be >= 0");
  if (samples > 0 && (!variants.empty() || !counts.empty()))
    throw UsageError("--samples = " + std::to_string(samples) + ": only with a plain run (not with --alternate or --variant)");
  if (!(length_scale > 0) || !std::isfinite(length_scale))
    throw UsageError("--length-scale = " + format_double(length_scale) + ": must be > 0");
  if (length_scale != 1.0 && initial.empty()) throw UsageError("--length-scale: only with --initial");

  SimulationParams p = preset_params(preset, ratio);
  p.numerics.dt = dt;
  p.numerics.threads = threads;
  p.drum.omega = omega;
  p.numerics.skin = skin;
  for (const std::string& v : variants) with_overrides(p, v);  // refused before any work is done
  const int64_t rss0 = resident_bytes();
  const auto t_setup = std::chrono::steady_clock::now();
  Simulation sim = initial.empty() ? build_scene(p)
                   : length_scale == 1.0 ? Simulation(read_lammps_data(initial, p))
                                         : Simulation(tile_bed(read_lammps_data(initial, p), length_scale));
  if (!variants.empty()) {
    sim.run(warmup);
    std::vector<Simulation> sims;
    std::vector<std::string> labels = {"base"};
    sims.push_back(std::move(sim));
    for (const std::string& v : variants) {
      SimulationState state = sims.front().state();
      state.params = with_overrides(state.params, v);
      sims.emplace_back(std::move(state));
      labels.push_back(v);
    }
    const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_setup).count();
    return report_variants(sims, labels, steps, block, warmup, setup_s, format);
  }
  if (counts.empty()) {
    sim.run(warmup);
  } else {
    // The warm-up, too, in blocks with each count in turn: every count's team has run (threads
    // started, caches filled, split measured) before the first timed block.
    for (int64_t done = 0, k = 0; done < warmup; done += block, ++k)
      run_block(sim, kinds[k % kinds.size()], std::min(block, warmup - done));
  }
  const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_setup).count();

  const int64_t builds0 = sim.state().neighbor_builds;
  const StepTimings timings0 = sim.timings();
  const int64_t contacts0 = sim.last_stats().pair_contacts_total;
  if (!counts.empty()) return report_alternating(sim, counts, kinds, steps, block, warmup, setup_s, format, rss0);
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
  const double bytes_per_particle = static_cast<double>(resident_bytes() - rss0) / n;
  const StepTimings& tm = sim.timings();
  const double per_step = 1e3 / static_cast<double>(steps);  // seconds -> ms per step
  const double ms_integrate = (tm.integrate - timings0.integrate) * per_step;
  const double ms_pairs = (tm.pairs - timings0.pairs) * per_step;
  const double ms_gather = (tm.gather - timings0.gather) * per_step;
  const double ms_rebuild = (tm.rebuild - timings0.rebuild) * per_step;
  // Observation samples on the final state (after the hash: they append to its log): the whole
  // record_sample, and the noise floor with q and the contact mixing index alone.
  double sample_ms = 0.0, floor_index_ms = 0.0;
  const int64_t steps_per_sample = std::llround(p.observe.sample_interval / sim.constants().dt);
  if (samples > 0) {
    const auto t1 = std::chrono::steady_clock::now();
    for (int64_t k = 0; k < samples; ++k) record_sample(sim);
    const auto t2 = std::chrono::steady_clock::now();
    for (int64_t k = 0; k < samples; ++k) {
      const SimulationState& st = sim.state();
      const SegregationProfile prof =
          segregation_profile(st, p.drum.radius, p.drum.length, p.observe.segregation, p.scene.seed, st.step);
      const ContactStats c = contact_stats(st, sim.neighbors(), p.drum.radius, p.drum.length, p.observe.segregation);
      if (prof.z.empty() || c.pair_contacts < 0) std::printf("?\n");  // keep the work
    }
    const auto t3 = std::chrono::steady_clock::now();
    sample_ms = 1e3 * std::chrono::duration<double>(t2 - t1).count() / static_cast<double>(samples);
    floor_index_ms = 1e3 * std::chrono::duration<double>(t3 - t2).count() / static_cast<double>(samples);
  }
  const double interval_ms = static_cast<double>(steps_per_sample) * 1e3 * seconds / static_cast<double>(steps);
  if (format == "json") {
    std::printf(
        "{\"particles\": %zu, \"steps\": %lld, \"threads\": %d, \"seconds\": %.6f, \"particle_steps_per_s\": %.1f, "
        "\"ms_per_step\": %.6f, \"contacts_per_particle\": %.4f, \"neighbor_rebuilds\": %lld, \"dt\": %.9g, "
        "\"warmup_steps\": %lld, \"setup_seconds\": %.3f, \"bytes_per_particle\": %.1f, \"state_hash\": \"%s\", \"version\": \"%s\", "
        "\"git_commit\": \"%s\", \"simd\": \"%s\", \"ms_per_step_parts\": {\"integrate\": %.4f, \"pairs\": %.4f, \"gather\": %.4f, "
        "\"rebuild\": %.4f}, \"samples\": %lld, \"sample_ms\": %.4f, \"floor_index_ms\": %.4f, "
        "\"steps_per_sample\": %lld, \"sample_share\": %.6g, \"floor_index_share\": %.6g}\n",
        s.size(), static_cast<long long>(steps), used_threads, seconds, pss, 1e3 * seconds / steps, cpp,
        static_cast<long long>(rebuilds), sim.constants().dt, static_cast<long long>(warmup), setup_s, bytes_per_particle, hash.c_str(),
        engine_version(), engine_git_commit(), sim.simd_kernel(), ms_integrate, ms_pairs, ms_gather, ms_rebuild,
        static_cast<long long>(samples), sample_ms, floor_index_ms, static_cast<long long>(steps_per_sample),
        sample_ms / interval_ms, floor_index_ms / interval_ms);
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
    std::printf("memory / particle    %.0f bytes (resident growth since start-up)\n", bytes_per_particle);
    std::printf("ms / step by part    integrate %.3f, pairs %.3f, gather+walls %.3f, rebuild %.3f\n", ms_integrate,
                ms_pairs, ms_gather, ms_rebuild);
    std::printf("state_hash           %s\n", hash.c_str());
    if (samples > 0) {
      std::printf("observation sample   %.3f ms (floor + q + mixing index %.3f ms), mean of %lld\n", sample_ms,
                  floor_index_ms, static_cast<long long>(samples));
      std::printf("sample interval      %.6g s = %lld steps = %.1f ms at this speed: samples cost %.4f %% "
                  "(floor + index %.4f %%)\n",
                  p.observe.sample_interval, static_cast<long long>(steps_per_sample), interval_ms,
                  100.0 * sample_ms / interval_ms, 100.0 * floor_index_ms / interval_ms);
    }
  }
  return 0;
}

}  // namespace segwave
