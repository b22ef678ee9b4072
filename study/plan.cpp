#include "plan.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "catalogue.h"
#include "cli_util.h"
#include "progress.h"
#include "run_dir.h"
#include "scene.h"
#include "simulation.h"
#include "study_lock.h"
#include "sweep.h"
#include "version.h"

namespace segwave {

namespace fs = std::filesystem;

namespace {

constexpr const char* kCalibrationFile = "speed-calibration.txt";
constexpr double kCalibrationSeconds = 0.25;  // wall time of a calibration, after its warm-up
constexpr double kAbsurdFactor = 10.0;        // a run this many times the sweep's median is named
constexpr double kAbsurdSeconds = 7 * 86400.0;

const char* kPairName[3] = {"small-small", "small-large", "large-large"};
const char* kWallName[2] = {"small-wall", "large-wall"};

std::string g(double v, int digits = 3) { return format_g(v, digits); }

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The calibration's key: a speed measured by another build, host or thread count is not reused.
std::string calibration_key(int threads) {
  return "host = " + host_name() + "\nbuild = " + engine_git_commit() + " " + engine_build_flags() +
         "\nthreads = " + std::to_string(threads) + "\n";
}

// Steps the placed bed of `p` (falling behind the divider, as settling does) for about
// kCalibrationSeconds after a warm-up of one check interval; particle-steps per second.
double calibrate(SimulationParams p, int threads) {
  p.numerics.threads = threads;
  Simulation sim(place_particles(p));
  sim.set_divider(true);
  constexpr int64_t kChunk = 200;
  sim.run(kChunk, /*omega_on=*/false);
  const auto t0 = std::chrono::steady_clock::now();
  int64_t steps = 0;
  double seconds = 0;
  while (seconds < kCalibrationSeconds) {
    sim.run(kChunk, /*omega_on=*/false);
    steps += kChunk;
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return static_cast<double>(sim.state().size()) * static_cast<double>(steps) / seconds;
}

}  // namespace

Plan make_plan(const Sweep& sweep, int threads, int jobs, const Catalogue* catalogue) {
  Plan plan;
  plan.threads = threads;
  plan.jobs = jobs;
  std::vector<double> finished_speeds;
  std::optional<std::size_t> first_todo;
  for (std::size_t k = 0; k < sweep.runs.size(); ++k) {
    const SimulationParams& p = sweep.runs[k].params;
    const bool present[kNumSpecies] = {true, true};
    const DerivedConstants c = derive_constants(p, present);
    RunEstimate e;
    e.run = k;
    e.dt = c.dt;
    e.dt_given = p.numerics.dt > 0;
    double shortest = c.contact_time_pp[0];
    e.binding = kPairName[0];
    for (int i = 1; i < 3; ++i)
      if (c.contact_time_pp[i] < shortest) {
        shortest = c.contact_time_pp[i];
        e.binding = kPairName[i];
      }
    for (int s = 0; s < 2; ++s)
      if (c.contact_time_pw[s] < shortest) {
        shortest = c.contact_time_pw[s];
        e.binding = kWallName[s];
      }
    const ParticleCounts counts = particle_counts(p);
    e.particles = counts.small + counts.large;
    e.settle_steps = static_cast<int64_t>(std::ceil(p.scene.settle_max_time / c.dt));
    e.steps = std::llround(sweep.run.duration / c.dt);
    double settle_left = static_cast<double>(e.settle_steps);
    if (catalogue) {
      const RunView v = catalogue->view(k);
      if (v.status == RunStatus::done) {
        e.steps_done = e.steps;
      } else if (v.progress > 0) {
        e.steps_done = std::min(e.steps, static_cast<int64_t>(std::llround(v.progress * static_cast<double>(e.steps))));
      }
      if (v.status == RunStatus::done || v.progress > 0 || v.time > 0) settle_left = 0;
      // The speed a worker measured over its rotating steps (finished, or stopped after some).
      if (const auto pr = read_progress(catalogue->run_dir(k));
          pr && (pr->phase == Phase::done || pr->phase == Phase::interrupted) && pr->step > 0 &&
          std::isfinite(pr->particle_steps_per_s) && pr->particle_steps_per_s > 0)
        finished_speeds.push_back(pr->particle_steps_per_s);
    }
    e.particle_steps = static_cast<double>(e.particles) * (settle_left + static_cast<double>(e.steps - e.steps_done));
    if (e.particle_steps > 0 && !first_todo) first_todo = k;
    plan.runs.push_back(e);
  }

  // The speed: finished runs' recorded speeds, else a calibration (cached per host, build and
  // thread count in the output directory when it exists).
  if (!finished_speeds.empty()) {
    plan.speed = median(finished_speeds);
    plan.speed_source = "the median speed recorded by " + std::to_string(finished_speeds.size()) +
                        " of this study's runs while rotating";
  } else if (first_todo || !sweep.runs.empty()) {
    const fs::path cache = sweep.output_dir / kCalibrationFile;
    const std::string key = calibration_key(threads);
    std::error_code ec;
    if (fs::exists(cache, ec)) {
      try {
        const std::string text = read_text_file(cache);
        if (text.rfind(key, 0) == 0) {
          const std::string rest = text.substr(key.size());
          const std::string tag = "particle_steps_per_s = ";
          if (rest.rfind(tag, 0) == 0) plan.speed = std::strtod(rest.c_str() + tag.size(), nullptr);
        }
      } catch (const std::exception&) {
      }
      if (std::isfinite(plan.speed) && plan.speed > 0)
        plan.speed_source = "an earlier calibration on this host (" + cache.string() + ")";
      else
        plan.speed = 0;
    }
    if (!(plan.speed > 0)) {
      const std::size_t k = first_todo.value_or(0);
      try {
        plan.speed = calibrate(sweep.runs[k].params, threads);
      } catch (const std::exception& e) {
        // The run itself will say so; the plan only cannot tell the time.
        plan.speed = 0;
        plan.speed_source = "nowhere: the calibration on run " + sweep.runs[k].key + " failed (" + e.what() + ")";
        plan.warnings.push_back("warning: no time estimate: the calibration on run " + sweep.runs[k].key +
                                " failed: " + e.what());
      }
    }
    if (plan.speed > 0 && plan.speed_source.empty()) {  // calibrated just now
      const std::size_t k = first_todo.value_or(0);
      plan.speed_source = "a calibration just now: run " + sweep.runs[k].key + "'s placed bed stepped for " +
                          g(kCalibrationSeconds, 2) + " s on " + std::to_string(threads) +
                          " thread(s) (a falling bed has fewer contacts than a flowing one: optimistic, by 1.5x "
                          "to 2.3x where measured, docs/cluster.md; the runs' own speeds replace it once they have "
                          "rotated)";
      if (fs::is_directory(sweep.output_dir, ec)) {
        try {
          write_file_atomic(cache, key + "particle_steps_per_s = " + g(plan.speed, 6) + "\n");
        } catch (const std::exception&) {
        }
      }
    }
  }

  std::vector<double> walls;
  for (RunEstimate& e : plan.runs) {
    e.wall_s = plan.speed > 0 ? e.particle_steps / plan.speed : 0;
    plan.total_wall_s += e.wall_s;
    if (e.particle_steps > 0) walls.push_back(e.wall_s);
  }
  plan.core_hours = plan.total_wall_s * threads / 3600.0;
  const double mid = median(walls);
  for (const RunEstimate& e : plan.runs) {
    if (e.particle_steps <= 0) continue;
    const bool outlier = walls.size() > 1 && e.wall_s > kAbsurdFactor * mid && e.wall_s > 60;
    if (!outlier && e.wall_s < kAbsurdSeconds) continue;
    const RunSpec& r = sweep.runs[e.run];
    char ratio[40];
    std::snprintf(ratio, sizeof ratio, "%g", r.density_ratio);
    std::string w = "warning: run " + r.key + " (ratio " + ratio + ", replica " + std::to_string(r.replica) +
                    ") is estimated at " + format_duration(e.wall_s);
    if (outlier) w += ", " + g(e.wall_s / mid, 2) + "x the sweep's median run (" + format_duration(mid) + ")";
    w += ": dt = " + g(e.dt) + " s (" + (e.dt_given ? "numerics.dt" : e.binding + " contacts") + "), " +
         g(e.particle_steps) + " particle-steps; a mistyped value?";
    plan.warnings.push_back(w);
  }
  return plan;
}

std::string format_plan_table(const Sweep& sweep, const Plan& plan) {
  std::ostringstream out;
  char line[400];
  std::snprintf(line, sizeof line, "%-16s %7s %7s %10s %-12s %9s %12s %12s %12s %12s %14s\n", "run", "ratio", "replica",
                "dt [s]", "binding", "particles", "settle<=", "steps", "steps done", "particle-st.", "est. wall");
  out << line;
  for (const RunEstimate& e : plan.runs) {
    const RunSpec& r = sweep.runs[e.run];
    std::snprintf(line, sizeof line, "%-16s %7g %7d %10.4g %-12s %9lld %12lld %12lld %12lld %12.4g %14s\n",
                  r.key.c_str(), r.density_ratio, r.replica, e.dt, (e.dt_given ? "(given)" : e.binding.c_str()),
                  static_cast<long long>(e.particles), static_cast<long long>(e.settle_steps),
                  static_cast<long long>(e.steps), static_cast<long long>(e.steps_done), e.particle_steps,
                  e.particle_steps <= 0 ? "done" : plan.speed > 0 ? format_duration(e.wall_s).c_str() : "?");
    out << line;
  }
  out << "\nspeed: " << g(plan.speed) << " particle-steps/s per run on " << plan.threads << " thread(s), from "
      << plan.speed_source << "\n";
  out << "settling is counted at most (scene.settle_max_time / dt steps); the paper's beds settle in 0.4 to 0.7 s\n";
  out << format_plan_summary(sweep, plan);
  return out.str();
}

std::string format_plan_summary(const Sweep& sweep, const Plan& plan) {
  std::size_t todo = 0;
  double steps = 0, longest = 0;
  for (const RunEstimate& e : plan.runs)
    if (e.particle_steps > 0) {
      ++todo;
      steps += e.particle_steps;
      longest = std::max(longest, e.wall_s);
    }
  std::ostringstream out;
  if (todo == 0) {
    out << "plan: all " << sweep.runs.size() << " runs are done\n";
    return out.str();
  }
  // With `jobs` at a time the study takes at least the longest run and about total / jobs.
  const double span = std::max(longest, plan.total_wall_s / std::max(1, plan.jobs));
  if (!(plan.speed > 0)) {
    out << "plan: " << todo << " run(s) to do, " << g(steps) << " particle-steps; no time estimate (speed from "
        << plan.speed_source << ")\n";
    for (const std::string& w : plan.warnings) out << w << "\n";
    return out.str();
  }
  out << "plan: " << todo << " run(s) to do, " << g(steps) << " particle-steps, about " << format_duration(span)
      << " with " << plan.jobs << " at a time (" << g(plan.core_hours) << " core-hours on " << plan.threads
      << " thread(s) per run) at " << g(plan.speed) << " particle-steps/s per run\n";
  for (const std::string& w : plan.warnings) out << w << "\n";
  return out.str();
}

int study_plan(const std::string& sweep_file, int threads, int jobs, bool take_over) {
  const Sweep sweep = load_sweep(sweep_file);
  std::fputs(check_study_host(sweep.output_dir, /*writes=*/false, take_over).c_str(), stderr);
  threads = threads > 0 ? threads : std::max(1, sweep.threads);
  jobs = jobs > 0 ? jobs : sweep.jobs;
  std::optional<Catalogue> cat;
  std::error_code ec;
  if (fs::exists(sweep.output_dir / "results.sqlite", ec)) cat.emplace(sweep, /*create=*/false);
  const Plan plan = make_plan(sweep, threads, jobs, cat ? &*cat : nullptr);
  std::fputs(format_plan_table(sweep, plan).c_str(), stdout);
  return 0;
}

}  // namespace segwave
