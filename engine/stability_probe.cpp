#include "stability_probe.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <utility>

namespace segwave {

namespace {

SimulationState with_steps(const SimulationState& start, Integrator integrator, double n, bool allow_unstable) {
  SimulationState s = start;
  s.params.numerics.integrator = integrator;
  s.params.numerics.dt = 0.0;
  s.params.numerics.steps_per_contact = n;
  s.params.numerics.allow_unstable_dt = allow_unstable;
  return s;
}

std::string show(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

std::vector<LimitInSteps> limits_in_steps_per_contact(const SimulationState& state, Integrator integrator) {
  bool present[kNumSpecies] = {false, false};
  for (uint8_t sp : state.species) present[sp] = true;
  SimulationParams p = state.params;
  p.numerics.integrator = integrator;
  p.numerics.dt = 0.0;
  p.numerics.steps_per_contact = 1.0;  // dt = t_c,min
  const DerivedConstants c = derive_constants(p, present);
  std::vector<LimitInSteps> out;
  for (const StabilityLimit& l : stability_limits(c))
    out.push_back({l.name, l.pair, std::isfinite(l.max_dt) ? c.dt / l.max_dt : 0.0});
  return out;
}

ProbeOutcome run_probe(const SimulationState& start, Integrator integrator, double n, int64_t steps, bool omega_on) {
  ProbeOutcome out;
  Simulation sim(with_steps(start, integrator, n, /*allow_unstable=*/true));
  const int64_t step0 = sim.state().step;
  try {
    sim.run(steps, omega_on);
  } catch (const BlowUpError& e) {
    out.blew_up = true;
    out.message = e.what();
  }
  out.steps = sim.state().step - step0;
  out.final_state = sim.state();
  return out;
}

FailurePoint find_failure_point(const SimulationState& start, Integrator integrator, const FailureSearch& search) {
  if (!(search.n_failing >= 1.0 && search.n_failing < search.n_stable && search.resolution > 0 && search.steps > 0))
    throw std::invalid_argument("stability search: need 1 <= n_failing < n_stable, resolution > 0, steps > 0 (got " +
                                show(search.n_failing) + ", " + show(search.n_stable) + ", " +
                                show(search.resolution) + ", " + std::to_string(search.steps) + ")");
  FailurePoint f;
  f.integrator = integrator;
  f.limits = limits_in_steps_per_contact(start, integrator);
  for (const LimitInSteps& l : f.limits) f.guard_steps_per_contact = std::max(f.guard_steps_per_contact, l.steps_per_contact);
  const auto probe = [&](double n) {
    ++f.probes;
    return run_probe(start, integrator, n, search.steps, search.omega_on);
  };
  const ProbeOutcome top = probe(search.n_stable);
  if (top.blew_up)
    throw std::invalid_argument("stability search: N = " + show(search.n_stable) + " (" + integrator_name(integrator) +
                                ") already blows up: " + top.message);
  ProbeOutcome bottom = probe(search.n_failing);
  if (!bottom.blew_up)
    throw std::invalid_argument("stability search: N = " + show(search.n_failing) + " (" + integrator_name(integrator) +
                                ") survives " + std::to_string(search.steps) + " steps: nothing to bracket");
  f.n_stable = search.n_stable;
  f.n_failing = search.n_failing;
  f.failure = bottom.message;
  while (f.n_stable / f.n_failing > 1.0 + search.resolution) {
    const double mid = std::sqrt(f.n_stable * f.n_failing);
    ProbeOutcome o = probe(mid);
    if (o.blew_up) {
      f.n_failing = mid;
      f.failure = std::move(o.message);
    } else {
      f.n_stable = mid;
    }
  }
  try {
    Simulation refused(with_steps(start, integrator, f.n_failing, /*allow_unstable=*/false));
  } catch (const std::invalid_argument& e) {
    f.refusal = e.what();
  }
  return f;
}

}  // namespace segwave
