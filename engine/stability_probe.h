// The stability map (docs/physics.md, "Where methods fail: the map"): where a scene really
// fails as the time step grows, against the single-contact limits the guard checks. A probe
// runs a copy of a state for a number of steps at dt = t_c,min / N with the guard overridden;
// find_failure_point bisects N (in log N) between a failing and a stable value.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "simulation.h"

namespace segwave {

// One stability limit of stability_limits(), as the steps per contact N below which it bites:
// dt = t_c,min / N exceeds its max_dt when N < t_c,min / max_dt.
struct LimitInSteps {
  std::string name, pair;
  double steps_per_contact;  // 0 where the limit does not apply (max_dt infinite)
};
// For the state's parameters with numerics.integrator = `integrator` (dt from steps_per_contact).
std::vector<LimitInSteps> limits_in_steps_per_contact(const SimulationState& state, Integrator integrator);

struct ProbeOutcome {
  bool blew_up = false;
  int64_t steps = 0;       // steps completed before the stop (or all of them)
  std::string message;     // the BlowUpError's text: step, time, particle, quantity
  SimulationState final_state;  // the state at the stop (the step that blew up), for inspection
};

// A copy of `start` with numerics.integrator, steps_per_contact = n (numerics.dt = 0) and
// allow_unstable_dt = true, run for `steps` steps (drum turning when omega_on).
ProbeOutcome run_probe(const SimulationState& start, Integrator integrator, double n, int64_t steps, bool omega_on);

struct FailureSearch {
  double n_stable = 20;      // must survive (checked)
  double n_failing = 1;      // must blow up (checked; the smallest N validate() allows)
  double resolution = 0.01;  // stop when n_stable / n_failing < 1 + resolution
  int64_t steps = 5000;      // per probe
  bool omega_on = true;
};

struct FailurePoint {
  Integrator integrator{};
  double n_stable = 0;       // the smallest N seen to survive `steps` steps
  double n_failing = 0;      // the largest N seen to blow up
  int probes = 0;
  std::string failure;       // the blow-up at n_failing (what the user sees with the override)
  std::string refusal;       // what the guard says at n_failing without the override ("" if it accepts)
  std::vector<LimitInSteps> limits;  // the single-contact limits in N (the guard refuses below the largest)
  double guard_steps_per_contact = 0;  // the largest of them
};

// Throws std::invalid_argument when n_stable blows up or n_failing survives (no bracket).
FailurePoint find_failure_point(const SimulationState& start, Integrator integrator, const FailureSearch& search);

}  // namespace segwave
