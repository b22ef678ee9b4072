#include <gtest/gtest.h>

#include "params.h"

using namespace segwave;

TEST(Params, CanonicalTextIgnoresThreadCount) {
  SimulationParams a, b;
  b.numerics.threads = 3;
  EXPECT_EQ(canonical_text(a), canonical_text(b));
  EXPECT_EQ(params_hash(a), params_hash(b));
}

TEST(Params, HashChangesWithAnyPhysicalParameter) {
  SimulationParams a, b;
  b.scene.species[kSmall].density = 650.0;
  EXPECT_NE(params_hash(a), params_hash(b));
}
