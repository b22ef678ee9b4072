// The tiny drum of the end-to-end tests: about 300 particles (radius 10 mm, length 20 mm), the
// small spheres twice as dense as the large, settled to 3x the default rms speed, samples every
// 5 ms: a whole run takes a second or two.
#pragma once

#include "params.h"
#include "test_support.h"

namespace segwave::e2e {

inline SimulationParams tiny_drum() {
  SimulationParams p = test_support::small_test_drum(0.010, 0.020);
  p.scene.settle_speed_fraction = 0.03;
  p.observe.sample_interval = 0.005;
  return p;
}

}  // namespace segwave::e2e
