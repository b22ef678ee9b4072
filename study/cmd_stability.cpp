// `study stability`: the stability map (docs/physics.md, "Where methods fail: the map"). Builds
// a scene (placed and settled at the default N, then turned for --warmup seconds so that the
// bed flows), and for each integrator bisects the steps per contact N for the point where the
// scene blows up within --steps steps, against the single-contact limits the guard checks. It
// prints what a user sees on each side: the guard's refusal, and with the override the blow-up
// detector's message (step, particle, quantity).
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_util.h"
#include "lammps_data.h"
#include "presets.h"
#include "scene.h"
#include "stability_probe.h"

namespace po = boost::program_options;

namespace segwave {

namespace {

// JSON string literal (the messages hold no control characters, but quotes and backslashes).
std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

std::string brief(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// omega0 = sqrt(k_n / m_eff) of the stiffest contact kind present (pairs and walls) [1/s].
double stiffest_omega(const DerivedConstants& c) {
  double w = 0.0;
  for (int a = 0; a < kNumSpecies; ++a) {
    if (!c.species_present[a]) continue;
    w = std::max(w, std::sqrt(c.k_n * c.inv_mass[a]));
    for (int b = a; b < kNumSpecies; ++b)
      if (c.species_present[b]) w = std::max(w, std::sqrt(c.k_n * (c.inv_mass[a] + c.inv_mass[b])));
  }
  return w;
}

}  // namespace

int cmd_stability(const std::vector<std::string>& args) {
  double ratio = 2.0, warmup = 0.2, resolution = 0.01, n_stable = 20.0;
  int64_t steps = 5000;
  int threads = 1;
  bool resting = false;
  std::string preset = "small", integrator = "all", format = "table", initial;
  const std::string integrator_choices = integrator_list(" | ") + " | all";
  po::options_description desc("stability options");
  desc.add_options()
      ("preset", po::value(&preset)->default_value(preset),
       "scene: small (24 mm x 30 mm drum, about 670 particles) | demo (about 1,700) | paper (13,300)")
      ("ratio", po::value(&ratio)->default_value(ratio), "density ratio rho_small / rho_large (ignored with --initial)")
      ("initial", po::value(&initial), "start from this LAMMPS data file (paper drum) instead of settling")
      ("integrator", po::value(&integrator)->default_value(integrator), integrator_choices.c_str())
      ("warmup", po::value(&warmup)->default_value(warmup),
       "simulated seconds of rotation at N = 20 before probing (the bed flows) [s]")
      ("resting", po::bool_switch(&resting), "probe the settled bed in the resting drum (no warm-up, no rotation)")
      ("steps", po::value(&steps)->default_value(steps), "steps per probe: a run that lasts them is stable")
      ("resolution", po::value(&resolution)->default_value(resolution),
       "stop bisecting when N_stable / N_failing < 1 + this")
      ("n-stable", po::value(&n_stable)->default_value(n_stable), "the stable end of the bracket (checked)")
      ("threads", po::value(&threads)->default_value(threads), "OpenMP threads (0 = default; results never depend on it)")
      ("format", po::value(&format)->default_value(format), "table | json");
  po::variables_map vm;
  if (!parse_options("stability", args, desc, vm)) return 0;
  if (format != "table" && format != "json") throw UsageError("--format = \"" + format + "\": allowed: table, json");
  if (steps <= 0) throw UsageError("--steps = " + std::to_string(steps) + ": must be > 0");
  if (!(resolution > 0) || !(resolution < 1)) throw UsageError("--resolution = " + format_double(resolution) + ": must be in (0, 1)");
  if (!(n_stable > 1)) throw UsageError("--n-stable = " + format_double(n_stable) + ": must be > 1");
  if (!(warmup >= 0) || !std::isfinite(warmup)) throw UsageError("--warmup = " + format_double(warmup) + ": must be >= 0 [s]");
  if (threads < 0) throw UsageError("--threads = " + std::to_string(threads) + ": must be >= 0");
  std::vector<Integrator> integrators;
  if (integrator == "all") {
    integrators = all_integrators();
  } else {
    try {
      integrators = {integrator_from_name(integrator)};
    } catch (const std::invalid_argument& e) {
      throw UsageError("--integrator = \"" + integrator + "\": " + e.what() + ", or \"all\"");
    }
  }
  SimulationParams p;
  if (preset == "small") {
    p.drum.radius = 0.012;
    p.drum.length = 0.030;
    p.scene.n_total = 0;
    p.scene.species[kSmall].density = ratio * p.scene.species[kLarge].density;
  } else {
    p = preset_params(preset, ratio);
  }
  p.numerics.threads = threads;

  const auto wall0 = std::chrono::steady_clock::now();
  Simulation sim = initial.empty() ? build_scene(p) : Simulation(read_lammps_data(initial, p));
  const double dt_build = sim.constants().dt;
  if (!resting && warmup > 0) sim.run(std::llround(warmup / dt_build), /*omega_on=*/true);
  const SimulationState start = sim.state();
  const double omega_max = stiffest_omega(sim.constants());
  const double t_c_min = dt_build * sim.state().params.numerics.steps_per_contact;
  const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  FailureSearch search;
  search.n_stable = n_stable;
  search.resolution = resolution;
  search.steps = steps;
  search.omega_on = !resting;
  std::vector<FailurePoint> points;
  std::vector<double> seconds;
  for (Integrator in : integrators) {
    const auto t0 = std::chrono::steady_clock::now();
    points.push_back(find_failure_point(start, in, search));
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  const auto w_dt = [&](double n) { return omega_max * t_c_min / n; };
  const std::string scene = initial.empty() ? "preset " + preset + ", density ratio " + format_double(ratio) : initial;
  if (format == "json") {
    std::printf("{\"scene\": %s, \"particles\": %zu, \"resting\": %s, \"warmup_s\": %.6g, \"steps_per_probe\": %lld, "
                "\"t_c_min\": %.9g, \"omega0_max\": %.9g, \"setup_seconds\": %.3f, \"integrators\": [",
                quoted(scene).c_str(), start.size(), resting ? "true" : "false", resting ? 0.0 : warmup,
                static_cast<long long>(steps), t_c_min, omega_max, setup_s);
    for (std::size_t k = 0; k < points.size(); ++k) {
      const FailurePoint& f = points[k];
      std::printf("%s{\"integrator\": \"%s\", \"n_failing\": %.6g, \"n_stable\": %.6g, \"omega0_dt_at_failure\": %.6g, "
                  "\"guard_steps_per_contact\": %.6g, \"failure_over_guard\": %.6g, \"probes\": %d, \"seconds\": %.3f, "
                  "\"failure\": %s, \"refusal\": %s, \"limits\": [",
                  k ? ", " : "", integrator_name(f.integrator), f.n_failing, f.n_stable, w_dt(f.n_failing),
                  f.guard_steps_per_contact, f.n_failing / f.guard_steps_per_contact, f.probes, seconds[k],
                  quoted(f.failure).c_str(), quoted(f.refusal).c_str());
      for (std::size_t l = 0; l < f.limits.size(); ++l)
        std::printf("%s{\"name\": %s, \"pair\": %s, \"steps_per_contact\": %.6g}", l ? ", " : "",
                    quoted(f.limits[l].name).c_str(), quoted(f.limits[l].pair).c_str(), f.limits[l].steps_per_contact);
      std::printf("]}");
    }
    std::printf("]}\n");
    return 0;
  }
  std::printf("scene            %s, %zu particles, %s\n", scene.c_str(), start.size(),
              resting ? "settled bed in the resting drum" : ("after " + brief(warmup) + " s of rotation").c_str());
  std::printf("probe            %lld steps at dt = t_c,min / N (t_c,min = %.4g s), drum %s; the stiffest contact has "
              "omega0 = %.4g 1/s\n",
              static_cast<long long>(steps), t_c_min, resting ? "at rest" : "turning", omega_max);
  for (std::size_t k = 0; k < points.size(); ++k) {
    const FailurePoint& f = points[k];
    std::printf("\n%s (%d probes, %.1f s)\n", integrator_name(f.integrator), f.probes, seconds[k]);
    std::printf("  blows up below  N = %.4g (omega0 dt = %.4g); stable at N = %.4g\n", f.n_failing, w_dt(f.n_failing),
                f.n_stable);
    std::printf("  guard refuses   N < %.4g (the largest single-contact limit); failure / guard = %.3f\n",
                f.guard_steps_per_contact, f.n_failing / f.guard_steps_per_contact);
    for (const LimitInSteps& l : f.limits)
      if (l.steps_per_contact > 0)
        std::printf("    %-58s %-12s N = %.4g\n", l.name.c_str(), l.pair.c_str(), l.steps_per_contact);
    std::printf("  at N = %.4g with numerics.allow_unstable_dt: %s\n", f.n_failing, f.failure.c_str());
    std::printf("  at N = %.4g without it: %s\n", f.n_failing,
                f.refusal.empty() ? "accepted (inside every single-contact limit)" : f.refusal.c_str());
  }
  return 0;
}

}  // namespace segwave
