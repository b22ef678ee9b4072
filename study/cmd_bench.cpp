// `study bench`: times the paper scene; the figure the LAMMPS comparison divides by.
#include <omp.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "cli_util.h"
#include "lammps_data.h"
#include "presets.h"
#include "scene.h"
#include "simulation.h"
#include "version.h"

namespace po = boost::program_options;

namespace segwave {

int cmd_bench(const std::vector<std::string>& args) {
  double ratio = 0.5, dt = 0.0, omega = 1.5, skin = 0.0;
  int64_t steps = 20000, warmup = 2000;
  int threads = 0;
  std::string format = "table", initial, preset = "paper";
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
      ("format", po::value(&format)->default_value(format), "table | json");
  po::variables_map vm;
  if (!parse_options("bench", args, desc, vm)) return 0;
  if (format != "table" && format != "json") throw UsageError("--format = \"" + format + "\": allowed: table, json");
  if (steps <= 0) throw UsageError("--steps = " + std::to_string(steps) + ": must be > 0");
  if (warmup < 0) throw UsageError("--warmup = " + std::to_string(warmup) + ": must be >= 0");
  if (threads < 0) throw UsageError("--threads = " + std::to_string(threads) + ": must be >= 0");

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
