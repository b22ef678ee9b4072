#include "run_loop.h"

#include <algorithm>
#include <cmath>

#include "observations.h"

namespace segwave {

int64_t sample_step(std::size_t j, double sample_interval, double dt) {
  return std::llround(static_cast<double>(j) * sample_interval / dt);
}

bool run_sampled(Simulation& sim, int64_t total_steps, double sample_interval, int64_t max_chunk,
                 const RunLoopHooks& hooks) {
  const double dt = sim.constants().dt;
  while (sim.state().step < total_steps) {
    if (hooks.stop && hooks.stop()) return false;
    const int64_t step = sim.state().step;
    int64_t until = std::min(total_steps, step + max_chunk);
    const int64_t next_sample = sample_step(sim.state().observations.samples(), sample_interval, dt);
    if (next_sample > step) until = std::min(until, next_sample);
    if (hooks.next_event) until = std::min(until, hooks.next_event(step));
    sim.run(until - step);
    const SimulationState& s = sim.state();
    const bool sampled = s.step == sample_step(s.observations.samples(), sample_interval, dt);
    if (sampled) record_sample(sim);
    if (hooks.after) hooks.after(sampled);
  }
  return true;
}

}  // namespace segwave
