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

TEST(Params, CanonicalTextRoundTripsBitForBit) {
  SimulationParams a;
  a.drum.omega = 0.1 + 0.2;  // not exactly representable in few digits
  a.scene.species[kSmall].density = 1300.0 / 3.0;
  a.numerics.integrator = Integrator::symplectic_euler;
  a.contact.clip_attraction = true;
  a.scene.seed = 18446744073709551615ULL;
  a.observe.segregation.rings = 7;
  const SimulationParams b = params_from_canonical_text(canonical_text(a));
  EXPECT_EQ(canonical_text(a), canonical_text(b));
  EXPECT_EQ(a.drum.omega, b.drum.omega);  // exact: 17 significant digits round-trip a double
  EXPECT_EQ(a.scene.species[kSmall].density, b.scene.species[kSmall].density);
}

TEST(Params, ParameterTextWithAnUnknownOrMissingKeyIsRefused) {
  const std::string text = canonical_text(SimulationParams{});
  EXPECT_THROW(params_from_canonical_text(text + "drum.colour = 3\n"), std::invalid_argument);
  const std::size_t line = text.find("drum.omega");
  std::string missing = text;
  missing.erase(line, text.find('\n', line) - line + 1);
  EXPECT_THROW(params_from_canonical_text(missing), std::invalid_argument);
  std::string bad = text;
  bad.replace(text.find("= ", line) + 2, 3, "abc");
  EXPECT_THROW(params_from_canonical_text(bad), std::invalid_argument);
}
