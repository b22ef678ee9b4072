// A small drum for regression tests: the paper's particles in a 24 mm drum, about 700 particles.
#pragma once

#include "params.h"

namespace segwave::test_scenes {

inline SimulationParams small_drum(double ratio = 2.0) {
  SimulationParams p;
  p.drum.radius = 0.012;
  p.drum.length = 0.030;
  p.scene.n_total = 0;  // counts from fill and solid fraction
  p.scene.species[kSmall].density = ratio * p.scene.species[kLarge].density;
  return p;
}

}  // namespace segwave::test_scenes
