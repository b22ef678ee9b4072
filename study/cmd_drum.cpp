// `study drum`: one drum run with live progress, printing its observables as it goes:
// kinetic energy per particle, the largest overlap, contacts per particle, the dynamic angle
// of repose [degrees], the slice-averaged segregation q and the wave front (docs/observables.md).
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli_util.h"
#include "observations.h"
#include "presets.h"
#include "scene.h"
#include "simulation.h"

namespace po = boost::program_options;

namespace segwave {

int cmd_drum(const std::vector<std::string>& args) {
  double ratio = 2.0, duration = 2.0, sample = 0.1, spc = 20.0, stiffness = 1.0;
  int threads = 0;
  uint64_t seed = 1;
  std::string preset = "demo", integrator = "velocity_verlet";
  po::options_description desc("drum options");
  desc.add_options()
      ("preset", po::value(&preset)->default_value(preset), "scene: demo (about 1,700 particles) | paper (13,300)")
      ("ratio", po::value(&ratio)->default_value(ratio), "density ratio rho_small / rho_large")
      ("time", po::value(&duration)->default_value(duration), "simulated time after rotation starts [s]")
      ("sample", po::value(&sample)->default_value(sample), "observable sampling interval [s]")
      ("steps-per-contact", po::value(&spc)->default_value(spc), "dt = t_c,min / this")
      ("stiffness-scale", po::value(&stiffness)->default_value(stiffness), "multiplies K_n")
      ("integrator", po::value(&integrator)->default_value(integrator), "velocity_verlet | predictor_verlet")
      ("seed", po::value(&seed)->default_value(seed), "placement seed")
      ("threads", po::value(&threads)->default_value(threads), "OpenMP threads (0 = default)");
  po::variables_map vm;
  if (!parse_options("drum", args, desc, vm)) return 0;
  if (!(ratio > 0) || !std::isfinite(ratio)) throw UsageError("--ratio = " + std::to_string(ratio) + ": must be > 0");
  if (!(duration > 0)) throw UsageError("--time = " + std::to_string(duration) + ": must be > 0 [s]");
  if (!(sample > 0)) throw UsageError("--sample = " + std::to_string(sample) + ": must be > 0 [s]");

  SimulationParams p = preset_params(preset, ratio);
  p.numerics.steps_per_contact = spc;
  p.numerics.stiffness_scale = stiffness;
  p.numerics.integrator = integrator_from_name(integrator);
  p.numerics.threads = threads;
  p.scene.seed = seed;
  p.observe.sample_interval = sample;

  const auto wall0 = std::chrono::steady_clock::now();
  const auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };
  std::printf("segwave drum: preset %s, density ratio %g, %s, %d threads\n", preset.c_str(), ratio,
              integrator.c_str(), threads > 0 ? threads : omp_get_max_threads());
  Simulation sim(place_particles(p));
  for (const auto& w : sim.warnings()) std::printf("%s\n", w.c_str());
  const DerivedConstants& c = sim.constants();
  std::printf("%zu particles, dt = %.4g s (t_c,min / %g), skin %.3g m\n", sim.state().size(), c.dt, spc, c.skin);
  std::fflush(stdout);
  const SettleReport rep = settle(sim);
  std::printf("settled in %.3f s simulated (%lld steps, %.1f s wall): rms speed %.3g m/s < %.3g m/s\n", rep.time,
              static_cast<long long>(rep.steps), wall(), rep.rms_speed, rep.speed_threshold);
  std::printf("%8s %11s %9s %8s %7s %7s %9s %9s %8s %8s\n", "t [s]", "KE/part [J]", "overlap/d", "contacts",
              "angle", "q_mean", "front [m]", "p-steps/s", "wall", "ETA");
  const int64_t total_steps = static_cast<int64_t>(std::llround(duration / c.dt));
  const int64_t sample_steps = std::max<int64_t>(1, std::llround(sample / c.dt));
  const double n = static_cast<double>(sim.state().size());
  const double wall_start = wall();
  while (sim.state().step < total_steps) {
    int64_t todo = std::min(sample_steps, total_steps - sim.state().step);
    if (total_steps - sim.state().step - todo < sample_steps / 2) todo = total_steps - sim.state().step;
    sim.run(todo);
    const SimulationState& s = sim.state();
    const double elapsed = wall() - wall_start;
    const double rate = static_cast<double>(s.step) / elapsed;
    record_sample(sim);
    const ObservationLog& log = s.observations;
    const std::size_t k = log.samples() - 1;
    std::printf("%8.3f %11.4g %9.3g %8.3f %7.2f %7.3f %9.4f %9.3g %8s %8s\n", s.time, log[obs("kinetic_energy")][k],
                log[obs("max_overlap")][k], log[obs("contacts_per_particle")][k], log[obs("angle_of_repose")][k],
                log[obs("q_mean")][k], log[obs("front")][k], rate * n, format_duration(elapsed).c_str(),
                format_duration(static_cast<double>(total_steps - s.step) / rate).c_str());
    std::fflush(stdout);
  }
  // The final segregation profile q(z), as one row of the paper's Fig. 3.
  const ObservationLog& log = sim.state().observations;
  const std::size_t last = log.samples() - 1;
  std::printf("\nq(t = %.3f s, z):\n%10s %8s\n", log.time[last], "z [mm]", "q");
  for (std::size_t k = 0; k < log.slices(); ++k)
    std::printf("%10.1f %8.3f\n", 1e3 * log.slice_z[k], log[obs("q")][last * log.slices() + k]);
  return 0;
}

}  // namespace segwave
