// `study plan SWEEP`: the cost of a sweep before it runs. Per run: the time step, the pair kind
// whose contact sets it, the steps (settling at most, and rotating), particle-steps and the
// estimated wall time at this machine's speed; the total in core-hours. The speed comes from the
// study's finished runs where there are some (the median of their recorded particle-steps per
// second), else from a cached or a new short calibration (the sweep's scene stepped in this
// process for about a quarter of a second), and the plan says which.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace segwave {

struct Sweep;
class Catalogue;

struct RunEstimate {
  std::size_t run = 0;          // index into the sweep's runs
  double dt = 0;                // [s]
  std::string binding;          // the pair kind whose contact time sets dt ("small-small", ...)
  bool dt_given = false;        // numerics.dt was set: it is not derived from a contact time
  int64_t particles = 0;
  int64_t settle_steps = 0;     // at most (scene.settle_max_time / dt)
  int64_t steps = 0;            // rotating steps (duration / dt)
  int64_t steps_done = 0;       // rotating steps already done (its newest checkpoint)
  double particle_steps = 0;    // still to do, settling counted at most
  double wall_s = 0;            // estimated wall time still to do [s]
};

struct Plan {
  std::vector<RunEstimate> runs;
  int threads = 1;
  int jobs = 1;
  double speed = 0;             // particle-steps per second of one run at `threads`
  std::string speed_source;     // where the speed comes from, in words
  double total_wall_s = 0;      // sum over the runs [s]
  double core_hours = 0;        // total_wall_s * threads / 3600
  std::vector<std::string> warnings;  // absurd estimates, each naming its run
};

// `catalogue`: the study's database, for finished runs' speeds (nullptr: none yet).
Plan make_plan(const Sweep& sweep, int threads, int jobs, const Catalogue* catalogue);

// The table of `study plan` and the one-paragraph summary `study run` prints.
std::string format_plan_table(const Sweep& sweep, const Plan& plan);
std::string format_plan_summary(const Sweep& sweep, const Plan& plan);

int study_plan(const std::string& sweep_file, int threads, int jobs, bool take_over = false);

}  // namespace segwave
