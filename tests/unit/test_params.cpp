#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <string>

#include "param_table.h"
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

TEST(Params, SmallDensityIsTheRatioTimesTheLargeOne) {
  SimulationParams p;
  p.scene.species[kLarge].density = 2000.0;
  set_density_ratio(p, 0.25);
  EXPECT_EQ(p.scene.species[kSmall].density, 500.0);
  EXPECT_EQ(p.scene.species[kLarge].density, 2000.0);
}

// ---------------------------------------------------------------------------------------------
// The parameter table (engine/param_table.h).

namespace {

// The error of check_param, or nullopt when the value is in range.
std::optional<ParamError> range_error(const ParamSpec& spec, const SimulationParams& p) {
  try {
    check_param(spec, p);
  } catch (const ParamError& e) {
    return e;
  }
  return std::nullopt;
}

}  // namespace

// Every bound of every entry is checked as written (inclusive or exclusive), a value just past it
// is refused, and the error names the entry's key and says what its range text says.
TEST(ParamTable, EveryRangeIsCheckedAtItsBoundsAndTheErrorSaysTheRange) {
  int bounds = 0;
  for (const ParamSpec& spec : param_table()) {
    const ParamType type = param_type(spec);
    if (type == ParamType::boolean || type == ParamType::name) continue;
    SCOPED_TRACE(spec.key);
    const SimulationParams defaults;
    EXPECT_FALSE(range_error(spec, defaults)) << "the default is out of its own range";
    for (const auto& [bound, upward] : {std::pair(spec.range.lower, false), std::pair(spec.range.upper, true)}) {
      if (bound.kind == ParamBound::none) continue;
      ++bounds;
      const double at = bound.param ? defaults.drum.length : bound.value;
      ASSERT_TRUE(!bound.param || std::string(bound.param) == "drum.length");
      // The next value up or down (the smallest normal one next to 0: a subnormal is refused).
      const auto next = [&](double sign) {
        if (type != ParamType::real) return at + sign;
        return at == 0.0 ? sign * std::numeric_limits<double>::min() : std::nextafter(at, sign * 1e300);
      };
      const double outside = next(upward ? 1 : -1), inside = next(upward ? -1 : 1);
      if (type == ParamType::uint64 && outside < 0) continue;  // no value below 0
      const auto with = [&](double v) {
        SimulationParams p;
        set_param(spec, p, v);
        return p;
      };
      EXPECT_FALSE(range_error(spec, with(inside))) << inside;
      EXPECT_EQ(range_error(spec, with(at)).has_value(), bound.kind == ParamBound::exclusive) << at;
      const auto error = range_error(spec, with(outside));
      ASSERT_TRUE(error) << outside;
      EXPECT_EQ(error->key(), spec.key);
      EXPECT_EQ(error->allowed(), param_must_be(spec));
      EXPECT_EQ(error->allowed().rfind("must be " + param_range_text(ParamSpec{spec.key, spec.field, "", spec.range, ""}), 0), 0u)
          << error->allowed();
    }
    if (type == ParamType::real) {
      SimulationParams p;
      set_param(spec, p, std::numeric_limits<double>::quiet_NaN());
      EXPECT_TRUE(range_error(spec, p)) << "NaN";
      set_param(spec, p, std::numeric_limits<double>::infinity());
      EXPECT_TRUE(range_error(spec, p)) << "inf";
    }
  }
  EXPECT_GE(bounds, 40);
}

TEST(ParamTable, ValidateReportsKeyValueAndAllowedAsData) {
  SimulationParams p;
  p.contact.restitution_pw = 1.0000001;
  try {
    validate(p);
    FAIL() << "accepted";
  } catch (const ParamError& e) {
    EXPECT_EQ(e.key(), "contact.restitution_pw");
    EXPECT_EQ(e.value(), "1.0000001");  // exact, not rounded into the range
    EXPECT_EQ(e.allowed(), "must be in (0, 1]");
    EXPECT_EQ(std::string(e.what()), "contact.restitution_pw = 1.0000001: must be in (0, 1]");
  }
  SimulationParams q;
  q.numerics.dt = -1;
  EXPECT_THROW(validate(q), std::invalid_argument);  // callers that catch invalid_argument still do
  try {
    validate(q);
  } catch (const ParamError& e) {
    EXPECT_EQ(std::string(e.what()), "numerics.dt = -1: must be >= 0 [s] (0 = t_c,min / steps_per_contact)");
  }
}

// The rules between parameters run after every range, with their own message.
TEST(ParamTable, DiameterRuleComesAfterTheRanges) {
  SimulationParams p;
  p.drum.radius = 0.0025;
  try {
    validate(p);
    FAIL() << "accepted";
  } catch (const ParamError& e) {
    EXPECT_EQ(std::string(e.what()), "scene.large.diameter = 0.003: must be smaller than drum.radius and drum.length / 2");
  }
  p.observe.segregation.rings = 0;
  try {
    validate(p);
    FAIL() << "accepted";
  } catch (const ParamError& e) {
    EXPECT_EQ(e.key(), "observe.segregation.rings");
  }
}

// A bound that is another parameter, and a range that holds only where another says so.
TEST(ParamTable, SliceWidthIsBoundByTheDrumAndStepsPerContactOnlyCountWithoutADt) {
  SimulationParams p;
  p.observe.segregation.slice_width = p.drum.length;
  EXPECT_NO_THROW(validate(p));
  p.drum.length = 0.06;
  p.observe.segregation.slice_width = 0.065;
  EXPECT_THROW(validate(p), ParamError);
  SimulationParams q;
  q.numerics.steps_per_contact = 0.5;
  EXPECT_THROW(validate(q), ParamError);
  q.numerics.dt = 1e-5;
  EXPECT_NO_THROW(validate(q));
}

// A subnormal real would write a parameter text that std::stod cannot read back.
TEST(ParamTable, SubnormalRealIsRefused) {
  SimulationParams p;
  p.observe.sample_interval = 5e-324;
  EXPECT_THROW(params_from_canonical_text(canonical_text(p)), std::invalid_argument);
  try {
    validate(p);
    FAIL() << "accepted";
  } catch (const ParamError& e) {
    EXPECT_EQ(e.key(), "observe.sample_interval");
    EXPECT_NE(e.allowed().find("not subnormal"), std::string::npos) << e.allowed();
  }
  p.observe.sample_interval = 0.5;
  p.contact.mu_pp = 0.0;  // zero is no subnormal
  EXPECT_NO_THROW(validate(p));
}

TEST(ParamTable, SetParamTakesTypedValuesAndRefusesOthers) {
  SimulationParams p;
  set_param(*find_param("drum.radius"), p, int64_t{2});
  EXPECT_EQ(p.drum.radius, 2.0);
  set_param(*find_param("observe.segregation.rings"), p, 9.0);  // an axis's integral double
  EXPECT_EQ(p.observe.segregation.rings, 9);
  set_param(*find_param("numerics.integrator"), p, std::string("predictor_verlet"));
  EXPECT_EQ(p.numerics.integrator, Integrator::predictor_verlet);
  set_param(*find_param("contact.rotation"), p, false);
  EXPECT_FALSE(p.contact.rotation);
  EXPECT_THROW(set_param(*find_param("observe.segregation.rings"), p, 2.5), std::invalid_argument);
  EXPECT_THROW(set_param(*find_param("observe.segregation.rings"), p, int64_t{1} << 40), std::invalid_argument);
  EXPECT_THROW(set_param(*find_param("scene.seed"), p, int64_t{-1}), std::invalid_argument);
  EXPECT_THROW(set_param(*find_param("contact.rotation"), p, 1.0), std::invalid_argument);
  EXPECT_THROW(set_param(*find_param("numerics.integrator"), p, std::string("rk4")), std::invalid_argument);
  EXPECT_EQ(find_param("drum.colour"), nullptr);
}

// Every entry: a key of the form group.name, a doc line, no key twice; the canonical text holds
// all but numerics.threads.
TEST(ParamTable, EveryEntryHasAKeyADocAndAPlaceInTheText) {
  std::set<std::string> keys;
  int in_text = 0;
  for (const ParamSpec& spec : param_table()) {
    EXPECT_TRUE(keys.insert(spec.key).second) << spec.key << " twice";
    EXPECT_NE(std::string(spec.key).find('.'), std::string::npos) << spec.key;
    EXPECT_GT(std::string(spec.doc).size(), 5u) << spec.key;
    in_text += spec.in_text;
    EXPECT_EQ(spec.in_text, std::string(spec.key) != "numerics.threads") << spec.key;
  }
  std::istringstream text(canonical_text(SimulationParams{}));
  int lines = 0;
  for (std::string line; std::getline(text, line);) ++lines;
  EXPECT_EQ(lines, in_text);
}
