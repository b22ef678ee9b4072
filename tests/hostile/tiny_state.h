// A state small enough to write, damage and read back hundreds of times a second: three dozen
// particles in a 20 mm drum, a few observation samples (every array of a checkpoint non-empty).
#pragma once

#include "observations.h"
#include "params.h"
#include "scene.h"
#include "simulation.h"
#include "state.h"
#include "test_support.h"

namespace segwave::hostile {

inline SimulationParams tiny_params() {
  SimulationParams p = test_support::small_test_drum(0.010, 0.012);
  p.scene.n_small = 24;
  p.scene.n_large = 12;
  p.numerics.threads = 1;
  return p;
}

inline const SimulationState& tiny_state() {
  static const SimulationState s = [] {
    Simulation sim(place_particles(tiny_params()));
    for (int k = 0; k < 3; ++k) {
      sim.run(10);
      record_sample(sim);
    }
    return sim.state();
  }();
  return s;
}

}  // namespace segwave::hostile
