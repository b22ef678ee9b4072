// `study drum`: one drum run with live progress, printing its observables as it goes:
// kinetic energy per particle, the largest overlap, contacts per particle, the dynamic angle
// of repose [degrees], the slice-averaged segregation q and the wave front (docs/observables.md).
// It steps with the study worker's loop (run_loop.h), so that `--params` of a study's run replays
// that run to the same bits.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>

#include "cli_util.h"
#include "format.h"
#include "lammps_data.h"
#include "observations.h"
#include "number_text.h"
#include "presets.h"
#include "run_dir.h"
#include "run_loop.h"
#include "scene.h"
#include "simulation.h"

namespace po = boost::program_options;

namespace segwave {

namespace {
constexpr int64_t kDrumMaxChunk = 4096;  // steps per engine call between samples (none of the bits depend on it)

// --initial: a LAMMPS data file's bed in the preset's drum. Bad input is a usage error naming the
// file: unreadable or malformed (the reader names the line), or a centre outside the drum.
SimulationState initial_bed(const std::string& file, const SimulationParams& p, const std::string& preset) {
  SimulationState s;
  try {
    s = read_lammps_data(file, p);
  } catch (const std::exception& e) {
    throw UsageError(std::string("--initial = ") + file + ": " + e.what());
  }
  const double R = s.params.drum.radius, half = 0.5 * s.params.drum.length;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3& x = s.position[i];
    if (std::hypot(x.x(), x.y()) > R || std::abs(x.z()) > half)
      throw UsageError("--initial = " + file + ": the atom at (" + format_g(x.x()) + ", " + format_g(x.y()) + ", " +
                       format_g(x.z()) + ") m lies outside the drum of --preset " + preset + " (radius " + format_g(R) +
                       " m, length " + format_g(2 * half) +
                       " m, axis along z, centred on the origin); allowed: every centre inside the drum");
  }
  return s;
}
}  // namespace

int cmd_drum(const std::vector<std::string>& args) {
  double ratio = 2.0, duration = 2.0, sample = 0.1, spc = 20.0, stiffness = 1.0;
  int threads = 0;
  uint64_t seed = 1;
  std::string preset = "demo", integrator = "velocity_verlet", params_file, initial, profile_file;
  const std::string integrator_choices = integrator_list(" | ");
  po::options_description desc("drum options");
  desc.add_options()
      ("preset", po::value(&preset)->default_value(preset), "scene: demo (about 1,700 particles) | paper (13,300)")
      ("params", po::value(&params_file),
       "a run's parameter file (<study output>/runs/<key>/params.txt): replay that run instead of a preset; "
       "with --time = its duration the final state_hash equals its final checkpoint's")
      ("initial", po::value(&initial),
       "start from this LAMMPS data file (atom_style sphere: the reference deck's settled bed) in the preset's "
       "drum instead of placing and settling; species and densities are the file's (--ratio and --seed do not apply)")
      ("profile", po::value(&profile_file),
       "also write every sample's slices to this CSV file at the end: t, z and every per-slice observable "
       "(as `study observe --format csv`, one row per sample and slice)")
      ("ratio", po::value(&ratio)->default_value(ratio), "density ratio rho_small / rho_large")
      ("time", po::value(&duration)->default_value(duration), "simulated time after rotation starts [s]")
      ("sample", po::value(&sample)->default_value(sample),
       "observable sampling interval [s] (with --params: the run's own unless given)")
      ("steps-per-contact", po::value(&spc)->default_value(spc), "dt = t_c,min / this")
      ("stiffness-scale", po::value(&stiffness)->default_value(stiffness), "multiplies K_n")
      ("integrator", po::value(&integrator)->default_value(integrator), integrator_choices.c_str())
      ("seed", po::value(&seed)->default_value(seed), "placement seed")
      ("threads", po::value(&threads)->default_value(threads), "OpenMP threads (0 = default; results never depend on it)");
  po::variables_map vm;
  if (!parse_options("drum", args, desc, vm)) return 0;
  if (!(duration > 0) || !std::isfinite(duration))
    throw UsageError("--time = " + std::to_string(duration) + ": must be > 0 [s]");
  if (!(sample > 0) || !std::isfinite(sample)) throw UsageError("--sample = " + std::to_string(sample) + ": must be > 0 [s]");

  SimulationParams p;
  if (!params_file.empty()) {
    for (const char* scene_option : {"preset", "ratio", "steps-per-contact", "stiffness-scale", "integrator", "seed"})
      if (!vm[scene_option].defaulted())
        throw UsageError(std::string("--") + scene_option + " with --params: the parameter file sets the whole run");
    if (!initial.empty()) throw UsageError("--initial with --params: the parameter file's run places its own bed");
    p = read_params_file(params_file);  // names the file and the problem
    if (!vm["sample"].defaulted()) p.observe.sample_interval = sample;
  } else {
    if (!initial.empty())
      for (const char* bed_option : {"ratio", "seed"})
        if (!vm[bed_option].defaulted())
          throw UsageError(std::string("--") + bed_option + " with --initial: the data file gives the particles");
    if (!(ratio > 0) || !std::isfinite(ratio)) throw UsageError("--ratio = " + std::to_string(ratio) + ": must be > 0");
    p = preset_params(preset, ratio);
    p.numerics.steps_per_contact = spc;
    p.numerics.stiffness_scale = stiffness;
    p.numerics.integrator = integrator_from_name(integrator);
    p.scene.seed = seed;
    p.observe.sample_interval = sample;
  }
  p.numerics.threads = threads;
  validate(p);
  // The profile file is opened (created) before any work, so that a path that cannot be written
  // is refused at once, not after the run.
  std::ofstream profile;
  if (!profile_file.empty()) {
    profile.open(profile_file, std::ios::binary | std::ios::trunc);
    if (!profile) throw UsageError("--profile = " + profile_file + ": cannot be written (" + std::strerror(errno) + ")");
  }

  const auto wall0 = std::chrono::steady_clock::now();
  const auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };
  std::printf("segwave drum: %s, %s, %d threads\n",
              !params_file.empty() ? ("parameters of " + params_file + " (run key " + params_hash(p) + ")").c_str()
              : !initial.empty()   ? ("preset " + preset + "'s drum, the particles of " + initial).c_str()
                                   : ("preset " + preset + ", density ratio " + text17(ratio)).c_str(),
              integrator_name(p.numerics.integrator), threads > 0 ? threads : omp_get_max_threads());
  // A data file's bed is read as it is (names the file and line when it cannot be); its species
  // set the time step.
  Simulation sim(initial.empty() ? place_particles(p) : initial_bed(initial, p, preset));
  for (const auto& w : sim.warnings()) std::printf("%s\n", w.c_str());
  const DerivedConstants& c = sim.constants();
  std::printf("%zu particles, dt = %.4g s (t_c,min / %g), skin %.3g m\n", sim.state().size(), c.dt,
              p.numerics.steps_per_contact, c.skin);
  std::fflush(stdout);
  if (initial.empty()) {
    const SettleReport rep = settle(sim);
    std::printf("settled in %.3f s simulated (%lld steps, %.1f s wall): rms speed %.3g m/s < %.3g m/s\n", rep.time,
                static_cast<long long>(rep.steps), wall(), rep.rms_speed, rep.speed_threshold);
  } else {
    const SimulationState& s = sim.state();
    const auto small = std::count(s.species.begin(), s.species.end(), static_cast<uint8_t>(kSmall));
    std::printf("started from %s as it is (no settling): %lld small, %lld large, densities %g and %g kg/m^3\n",
                initial.c_str(), static_cast<long long>(small), static_cast<long long>(s.size() - small),
                s.params.scene.species[kSmall].density, s.params.scene.species[kLarge].density);
  }
  std::printf("%8s %11s %9s %8s %7s %7s %9s %9s %8s %8s\n", "t [s]", "KE/part [J]", "overlap/d", "contacts",
              "angle", "q_mean", "front [m]", "p-steps/s", "wall", "ETA");
  // The study worker's loop (run_loop.h): the same samples of the same run as `study run`.
  const int64_t total_steps = std::llround(duration / c.dt);
  const double n = static_cast<double>(sim.state().size());
  const double wall_start = wall();
  const auto print_sample = [&] {
    const SimulationState& s = sim.state();
    const double elapsed = wall() - wall_start;
    const double rate = elapsed > 0 ? static_cast<double>(s.step) / elapsed : 0.0;
    const ObservationLog& log = s.observations;
    const std::size_t k = log.samples() - 1;
    std::printf("%8.3f %11.4g %9.3g %8.3f %7.2f %7.3f %9.4f %9.3g %8s %8s\n", s.time, log[obs("kinetic_energy")][k],
                log[obs("max_overlap")][k], log[obs("contacts_per_particle")][k], log[obs("angle_of_repose")][k],
                log[obs("q_mean")][k], log[obs("front")][k], rate * n, format_duration(elapsed).c_str(),
                rate > 0 ? format_duration(static_cast<double>(total_steps - s.step) / rate).c_str() : "?");
    std::fflush(stdout);
  };
  record_sample(sim);  // t = 0, as the worker
  print_sample();
  RunLoopHooks hooks;
  hooks.after = [&](bool sampled) {
    if (sampled) print_sample();
  };
  run_sampled(sim, total_steps, p.observe.sample_interval, kDrumMaxChunk, hooks);
  // The final segregation profile q(z), as one row of the paper's Fig. 3.
  const ObservationLog& log = sim.state().observations;
  if (profile.is_open()) {
    profile << "t,z";
    std::vector<std::size_t> per_slice;
    for (std::size_t i = 0; i < kObservableCount; ++i)
      if (kObservables[i].shape == ObservableShape::per_slice) {
        per_slice.push_back(i);
        profile << ',' << kObservables[i].name;
      }
    profile << '\n';
    for (std::size_t m = 0; m < log.samples(); ++m)
      for (std::size_t k = 0; k < log.slices(); ++k) {
        profile << db::format_number(log.time[m]) << ',' << db::format_number(log.slice_z[k]);
        for (std::size_t i : per_slice) {
          const double v = log.columns[i][m * log.slices() + k];
          profile << ',';
          if (std::isfinite(v)) profile << db::format_number(v);
        }
        profile << '\n';
      }
    profile.flush();
    if (!profile) throw std::runtime_error("--profile = " + profile_file + ": write failed");
  }
  const std::size_t last = log.samples() - 1;
  std::printf("\nq(t = %.3f s, z):\n%10s %8s\n", log.time[last], "z [mm]", "q");
  for (std::size_t k = 0; k < log.slices(); ++k)
    std::printf("%10.1f %8.3f\n", 1e3 * log.slice_z[k], log[obs("q")][last * log.slices() + k]);
  std::printf("\nstep %lld, state_hash %s\n", static_cast<long long>(sim.state().step),
              hex64(state_hash(sim.state())).c_str());
  return 0;
}

}  // namespace segwave
