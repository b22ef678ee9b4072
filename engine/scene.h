// Scene builder: the paper's two-band initial condition, deterministic from a seed.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "simulation.h"

namespace segwave {

struct ParticleCounts {
  int64_t small = 0;
  int64_t large = 0;
};

// Most particles a scene may hold (about 100 GB of state and neighbour list): a count beyond it
// is a mistake (or a damaged file), refused before anything is allocated for it.
inline constexpr int64_t kMaxParticles = 100'000'000;

// Counts from SceneParams (see the comment there); throws std::invalid_argument if a
// species count is zero, the total exceeds kMaxParticles or the drum cannot hold them.
ParticleCounts particle_counts(const SimulationParams& p);

// Places the particles without overlap on a jittered cubic lattice, filled from the bottom:
// small particles in z < 0, large in z > 0, at rest. Forces are not computed yet.
SimulationState place_particles(const SimulationParams& p);

struct SettleReport {
  int64_t steps = 0;
  double time = 0;             // simulated settling time [s]
  double rms_speed = 0;        // sqrt(<|v|^2>) over the particles, at the end [m/s]
  double speed_threshold = 0;  // settle_speed_fraction * sqrt(g d_small) [m/s]
  double ke_per_particle = 0;  // mean kinetic energy per particle at the end, for reports [J]
  bool stopped = false;        // `stop` asked to abandon settling (the bed is not settled)
};

// Root mean square of the particles' speeds, sqrt(<|v|^2>), unweighted [m/s].
double rms_speed(const SimulationState& s);

// Lets the placed bed settle under gravity in the resting drum, behind a frictionless divider
// plate at z = 0 that is removed at t = 0 (so the interface stays sharp), until the rms particle
// speed falls below settle_speed_fraction * sqrt(g d_small) (checked every 200 steps, after at
// least 0.05 s; docs/physics.md, "Building the scene");
// then restarts the clock: t = 0 is when rotation starts. Throws std::runtime_error if it
// does not settle within settle_max_time. `progress` (optional) is called at each check;
// `stop` (optional) too, after it: when it returns true, settle returns at once with
// `stopped` set, the divider still in and the clock not restarted (the caller discards the bed).
SettleReport settle(Simulation& sim,
                    const std::function<void(const SettleReport&)>& progress = nullptr,
                    const std::function<bool()>& stop = nullptr);

// place_particles + Simulation + settle.
Simulation build_scene(const SimulationParams& p, SettleReport* report = nullptr,
                       const std::function<void(const SettleReport&)>& progress = nullptr);

}  // namespace segwave
