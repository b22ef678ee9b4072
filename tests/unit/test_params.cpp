#include <gtest/gtest.h>

#include <sstream>
#include <string>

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

// The canonical text is the run key's input: run directories, checkpoints and committed results
// databases are found by it. These literals were written by the code before the parameter table
// (ed6eb14): the text must stay byte for byte what it was, for the defaults and for a set with
// every parameter off its default (tricky doubles, the largest seed, the other names).
namespace {

SimulationParams every_parameter_off_its_default() {
  SimulationParams p;
  p.drum = {.radius = 0.1 + 0.2, .length = 0.0625, .omega = -2.5, .gravity = 1.0 / 3.0};
  p.contact = {.k_n = 12345.678,
               .restitution_pp = 0.9,
               .restitution_pw = 1.0,
               .mu_pp = 0.0,
               .mu_pw = 1e-300,
               .k_s_ratio = 0.5,
               .gamma_s_ratio = 2.0,
               .clip_attraction = true,
               .wall_friction = WallFriction::viscous,
               .rotation = false};
  p.numerics = {.dt = 1.5e-6,
                .steps_per_contact = 33.3,
                .stiffness_scale = 0.25,
                .integrator = Integrator::predictor_verlet,
                .skin = 2e-4,
                .allow_unstable_dt = true,
                .blowup_overlap_fraction = 0.5,
                .threads = 7};
  p.scene.species[kSmall] = {0.0015, 1300.0 / 3.0};
  p.scene.species[kLarge] = {0.0045, 2500.0};
  p.scene.n_small = 100;
  p.scene.n_large = 9000000000LL;
  p.scene.n_total = 1;
  p.scene.fill_fraction = 0.3;
  p.scene.solid_fraction = 0.74;
  p.scene.seed = 18446744073709551615ULL;
  p.scene.settle_speed_fraction = 0.02;
  p.scene.settle_max_time = 4.5;
  p.observe.sample_interval = 0.125;
  p.observe.segregation = {.slice_width = 0.004, .rings = 7, .min_species_count = 11, .shuffles = 2};
  p.observe.front = {.threshold = 0.2, .penetration_fraction = 0.07, .margin = 0.0, .min_excess = 0.15};
  return p;
}

}  // namespace

TEST(Params, CanonicalTextOfTheDefaultsIsTheStoredText) {
  const std::string expected =
    "contact.clip_attraction = false\n"
    "contact.gamma_s_ratio = 1\n"
    "contact.k_n = 8000\n"
    "contact.k_s_ratio = 0.2857142857142857\n"
    "contact.mu_pp = 0.5\n"
    "contact.mu_pw = 0.5\n"
    "contact.restitution_pp = 0.57999999999999996\n"
    "contact.restitution_pw = 0.76000000000000001\n"
    "contact.rotation = true\n"
    "contact.wall_friction = spring\n"
    "drum.gravity = 9.8100000000000005\n"
    "drum.length = 0.070000000000000007\n"
    "drum.omega = 1.5\n"
    "drum.radius = 0.035000000000000003\n"
    "numerics.allow_unstable_dt = false\n"
    "numerics.blowup_overlap_fraction = 0.25\n"
    "numerics.dt = 0\n"
    "numerics.integrator = velocity_verlet\n"
    "numerics.skin = 0\n"
    "numerics.steps_per_contact = 20\n"
    "numerics.stiffness_scale = 1\n"
    "observe.front.margin = 3\n"
    "observe.front.min_excess = 0.10000000000000001\n"
    "observe.front.penetration_fraction = 0.050000000000000003\n"
    "observe.front.threshold = 0.10000000000000001\n"
    "observe.sample_interval = 0.5\n"
    "observe.segregation.min_species_count = 10\n"
    "observe.segregation.rings = 6\n"
    "observe.segregation.shuffles = 32\n"
    "observe.segregation.slice_width = 0.0050000000000000001\n"
    "scene.fill_fraction = 0.5\n"
    "scene.large.density = 1300\n"
    "scene.large.diameter = 0.0030000000000000001\n"
    "scene.n_large = 0\n"
    "scene.n_small = 0\n"
    "scene.n_total = 13300\n"
    "scene.seed = 1\n"
    "scene.settle_max_time = 3\n"
    "scene.settle_speed_fraction = 0.01\n"
    "scene.small.density = 1300\n"
    "scene.small.diameter = 0.002\n"
    "scene.solid_fraction = 0.64000000000000001\n";
  EXPECT_EQ(canonical_text(SimulationParams{}), expected);
  EXPECT_EQ(params_hash(SimulationParams{}), "d1d7356b2e6c9ada");
}

TEST(Params, CanonicalTextWithEveryParameterOffItsDefaultIsTheStoredText) {
  const std::string expected =
    "contact.clip_attraction = true\n"
    "contact.gamma_s_ratio = 2\n"
    "contact.k_n = 12345.678\n"
    "contact.k_s_ratio = 0.5\n"
    "contact.mu_pp = 0\n"
    "contact.mu_pw = 1e-300\n"
    "contact.restitution_pp = 0.90000000000000002\n"
    "contact.restitution_pw = 1\n"
    "contact.rotation = false\n"
    "contact.wall_friction = viscous\n"
    "drum.gravity = 0.33333333333333331\n"
    "drum.length = 0.0625\n"
    "drum.omega = -2.5\n"
    "drum.radius = 0.30000000000000004\n"
    "numerics.allow_unstable_dt = true\n"
    "numerics.blowup_overlap_fraction = 0.5\n"
    "numerics.dt = 1.5e-06\n"
    "numerics.integrator = predictor_verlet\n"
    "numerics.skin = 0.00020000000000000001\n"
    "numerics.steps_per_contact = 33.299999999999997\n"
    "numerics.stiffness_scale = 0.25\n"
    "observe.front.margin = 0\n"
    "observe.front.min_excess = 0.14999999999999999\n"
    "observe.front.penetration_fraction = 0.070000000000000007\n"
    "observe.front.threshold = 0.20000000000000001\n"
    "observe.sample_interval = 0.125\n"
    "observe.segregation.min_species_count = 11\n"
    "observe.segregation.rings = 7\n"
    "observe.segregation.shuffles = 2\n"
    "observe.segregation.slice_width = 0.0040000000000000001\n"
    "scene.fill_fraction = 0.29999999999999999\n"
    "scene.large.density = 2500\n"
    "scene.large.diameter = 0.0044999999999999997\n"
    "scene.n_large = 9000000000\n"
    "scene.n_small = 100\n"
    "scene.n_total = 1\n"
    "scene.seed = 18446744073709551615\n"
    "scene.settle_max_time = 4.5\n"
    "scene.settle_speed_fraction = 0.02\n"
    "scene.small.density = 433.33333333333331\n"
    "scene.small.diameter = 0.0015\n"
    "scene.solid_fraction = 0.73999999999999999\n";
  const SimulationParams p = every_parameter_off_its_default();
  EXPECT_EQ(canonical_text(p), expected);
  EXPECT_EQ(params_hash(p), "6e9ecc147d484e52");
  // Every line differs from the defaults' line: the literal covers every parameter.
  std::istringstream a(canonical_text(SimulationParams{})), b(expected);
  int lines = 0;
  for (std::string x, y; std::getline(a, x) && std::getline(b, y); ++lines) EXPECT_NE(x, y);
  EXPECT_EQ(lines, 42);
  EXPECT_EQ(params_from_canonical_text(expected).scene.seed, p.scene.seed);
}
