#include <gtest/gtest.h>

#include "scene.h"

using namespace segwave;

TEST(Scene, PlacementIsDeterministicFromTheSeed) {
  SimulationParams p;
  p.drum.radius = 0.012;
  p.drum.length = 0.024;
  p.scene.n_total = 0;
  const SimulationState a = place_particles(p), b = place_particles(p);
  EXPECT_EQ(state_hash(a), state_hash(b));
  p.scene.seed = 2;
  EXPECT_NE(state_hash(a), state_hash(place_particles(p)));
}
