// The stepping loop of a run after settling, one for the study's worker and `study drum`: the
// run advances to its last step, recording an observation sample at every step
// llround(j * sample_interval / dt) (j = the samples recorded so far, sample 0 at t = 0), in
// calls to the engine of at most `max_chunk` steps that also end at every step the caller has
// something due at (a checkpoint, a snapshot). Both therefore record the same samples of the same
// run, and their states hash alike (test `StudyDrum.ReplaysAStudyRunToTheSameStateHash`).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>

#include "simulation.h"

namespace segwave {

// The step of sample j.
int64_t sample_step(std::size_t j, double sample_interval, double dt);

struct RunLoopHooks {
  // The next step after `step` that the caller has something due at (INT64_MAX: nothing).
  std::function<int64_t(int64_t step)> next_event;
  // Checked before each call to the engine: true ends the loop at once.
  std::function<bool()> stop;
  // After each call, with whether it recorded a sample.
  std::function<void(bool sampled)> after;
};

// Runs `sim` to `total_steps`. Returns false when `stop` ended it early, true at the last step.
bool run_sampled(Simulation& sim, int64_t total_steps, double sample_interval, int64_t max_chunk,
                 const RunLoopHooks& hooks);

}  // namespace segwave
