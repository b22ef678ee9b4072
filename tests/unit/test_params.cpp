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
  a.numerics.integrator = Integrator::predictor_verlet;
  a.contact.wall_friction = WallFriction::viscous;
  a.contact.rotation = false;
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

// Symplectic Euler was velocity Verlet's trajectory under another name (docs/physics.md): a
// parameter text that still names it is refused with the reason and the allowed names.
TEST(Params, RetiredSymplecticEulerIsRefusedNamingTheAllowedIntegrators) {
  try {
    integrator_from_name("symplectic_euler");
    FAIL() << "symplectic_euler was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("numerics.integrator = \"symplectic_euler\": retired"), std::string::npos) << msg;
    EXPECT_NE(msg.find("leapfrog identity"), std::string::npos) << msg;
    EXPECT_NE(msg.find("allowed values are \"velocity_verlet\", \"predictor_verlet\""), std::string::npos) << msg;
  }
  EXPECT_THROW(wall_friction_from_name("sticky"), std::invalid_argument);
  EXPECT_EQ(wall_friction_from_name(wall_friction_name(WallFriction::viscous)), WallFriction::viscous);
}
