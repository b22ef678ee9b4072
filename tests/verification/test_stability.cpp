// Explicit-integration stability (PHYSICS.md, "Numerics: where methods fail"): one damped
// contact is stable for omega0 dt < 2 (sqrt(1 + zeta^2) - zeta); the constructor refuses a dt
// beyond any of the three limits; stability_limits() reports them with the right max_dt.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "contact_law.h"
#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

namespace {

// A large sphere resting on the bottom of the resting mantle under gravity: one damped linear
// contact (m_eff = m, e = 0.76, zeta = 0.087) about its equilibrium overlap m g / k_n. It starts
// 1e-6 of that overlap too deep, so the contact stays closed while a deviation grows 1e6-fold.
// allow_unstable_dt is needed on both sides of the wall limit: the constructor also checks the
// large-large pair, whose omega0 is sqrt(2) higher, although no pair can form here. The limit is
// the integrator's: omega0 dt < 2 (sqrt(1 + kappa^2 zeta^2) - kappa zeta), kappa = 1 for velocity
// Verlet, 2 for predictor Verlet (docs/physics.md).
class DampedWallContact : public ::testing::TestWithParam<Integrator> {
 protected:
  static constexpr double kPerturbation = 1e-6;
  static double kappa() { return GetParam() == Integrator::predictor_verlet ? 2.0 : 1.0; }
  static double limit() { return explicit_stability_limit(damping_ratio(SimulationParams{}.contact.restitution_pw), kappa()); }
  // Deviation of the overlap from equilibrium, relative to the initial one, after each step.
  std::vector<double> deviations(double fraction_of_limit, int steps) {
    SimulationParams p;
    p.numerics.threads = 1;
    p.numerics.integrator = GetParam();
    p.numerics.allow_unstable_dt = true;
    const double m = sphere_mass(p, kLarge), r = sphere_radius(p, kLarge);
    const double omega0 = std::sqrt(p.contact.k_n / m);
    p.numerics.dt = fraction_of_limit * limit() / omega0;
    const double rest_overlap = m * p.drum.gravity / p.contact.k_n;
    const double drum_radius = p.drum.radius;
    Simulation sim(make_state(p, {{kLarge, Vec3(0, -(drum_radius - r + rest_overlap * (1 + kPerturbation)), 0)}}));
    std::vector<double> out;
    for (int k = 0; k < steps; ++k) {
      sim.step(/*omega_on=*/false);
      const double overlap = r - (drum_radius - std::abs(sim.state().position[0].y()));
      out.push_back(std::abs(overlap - rest_overlap) / (kPerturbation * rest_overlap));
    }
    return out;
  }
};

// 2 % above the limit the step map has an eigenvalue of -1.307 (velocity Verlet) or -1.154
// (predictor Verlet): a period-2 oscillation. Run until it should have grown 1e5-fold; 1e3
// leaves room for the start-up transient.
TEST_P(DampedWallContact, GrowsExponentiallyTwoPercentAboveTheLimit) {
  const double zeta = damping_ratio(0.76);
  const double rho = growth_factor(GetParam(), 1.02 * limit(), zeta);
  ASSERT_NEAR(rho, GetParam() == Integrator::predictor_verlet ? 1.154 : 1.307, 1e-3);  // what the threshold rests on
  ASSERT_LT(growth_factor(GetParam(), 0.999 * limit(), zeta), 1.0) << "the limit is where the growth starts";
  const int steps = static_cast<int>(std::ceil(5.0 * std::log(10.0) / std::log(rho)));
  const std::vector<double> dev = deviations(1.02, steps);
  EXPECT_GT(std::max(dev[steps - 2], dev[steps - 1]), 1e3);
}

// 2 % below, the eigenvalues have modulus 0.83 (0.84): the deviation decays to the round-off
// floor of the position (1e-3 of the initial 2e-14 m) and never exceeds its initial size after
// step 100.
TEST_P(DampedWallContact, StaysBoundedTwoPercentBelowTheLimit) {
  ASSERT_LT(growth_factor(GetParam(), 0.98 * limit(), damping_ratio(0.76)), 0.85);
  const std::vector<double> dev = deviations(0.98, 2000);
  EXPECT_LT(*std::max_element(dev.begin() + 100, dev.end()), 1.0);
}

INSTANTIATE_TEST_SUITE_P(Integrators, DampedWallContact,
                         ::testing::Values(Integrator::velocity_verlet, Integrator::predictor_verlet),
                         [](const auto& info) { return std::string(integrator_name(info.param)); });

// Two large spheres far apart; gamma_s_ratio 0.5 keeps the viscous limit satisfied at this dt, so
// only the normal-contact limit of the large-large pair (omega0 = sqrt(2 k_n / m)) is violated.
SimulationState two_large_spheres(double fraction_of_normal_limit, double* max_dt = nullptr) {
  SimulationParams p = isolated_params();
  p.contact.gamma_s_ratio = 0.5;
  const double m_eff = 0.5 * sphere_mass(p, kLarge);
  const double limit_dt = verlet_stability_limit(damping_ratio(p.contact.restitution_pp)) /
                          std::sqrt(p.contact.k_n / m_eff);
  if (max_dt) *max_dt = limit_dt;
  p.numerics.dt = fraction_of_normal_limit * limit_dt;
  return make_state(p, {{kLarge, Vec3(-0.01, 0, 0)}, {kLarge, Vec3(0.01, 0, 0)}});
}

TEST(TimeStepCheck, ConstructorRefusesADtAboveTheNormalContactLimitNamingItAndTheLargestStableDt) {
  double max_dt = 0;
  SimulationState s = two_large_spheres(1.02, &max_dt);
  try {
    Simulation sim(std::move(s));
    FAIL() << "a dt 2 % above the normal-contact limit was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("normal contact"), std::string::npos) << msg;
    const std::string key = "largest stable dt is ";
    const std::size_t at = msg.find(key);
    ASSERT_NE(at, std::string::npos) << msg;
    // Printed with 6 significant digits: relative rounding below 1e-5.
    EXPECT_NEAR(std::strtod(msg.c_str() + at + key.size(), nullptr), max_dt, 1e-5 * max_dt) << msg;
  }
}

TEST(TimeStepCheck, ConstructorAcceptsADtJustBelowTheLimit) {
  EXPECT_NO_THROW(Simulation sim(two_large_spheres(0.98)));
}

TEST(TimeStepCheck, AllowUnstableDtRunsWithAWarningNamingTheLimit) {
  SimulationState s = two_large_spheres(1.02);
  s.params.numerics.allow_unstable_dt = true;
  Simulation sim(std::move(s));
  ASSERT_EQ(sim.warnings().size(), 1u);
  EXPECT_NE(sim.warnings()[0].find("normal contact"), std::string::npos) << sim.warnings()[0];
}

// Both species present, small ones lighter (density 650): each limit's worst case is known.
class StabilityLimits : public ::testing::Test {
 protected:
  void SetUp() override {
    p_ = isolated_params();
    p_.scene.species[kSmall].density = 650.0;
    p_.contact.k_s_ratio = 0.5;      // not the default, so a k_s = 2/7 k_n shortcut would show
    p_.contact.gamma_s_ratio = 3.0;
    p_.numerics.dt = 1e-6;
    const bool present[kNumSpecies] = {true, true};
    c_ = derive_constants(p_, present);
    for (const StabilityLimit& l : stability_limits(c_)) {
      if (l.name.rfind("normal contact", 0) == 0) normal_ = l;
      if (l.name.rfind("wall tangential spring", 0) == 0) spring_ = l;
      if (l.name.rfind("viscous tangential", 0) == 0) viscous_ = l;
    }
  }
  SimulationParams p_;
  DerivedConstants c_;
  StabilityLimit normal_{}, spring_{}, viscous_{};
};

// min over the three pair kinds (e = 0.58) and both sphere-wall contacts (e = 0.76) of
// 2 (sqrt(1 + zeta^2) - zeta) / omega0. Independent arithmetic: agreement to 1e-12.
TEST_F(StabilityLimits, NormalContactMaxDtIsTheSmallestOverPairsAndWalls) {
  const double m[2] = {sphere_mass(p_, kSmall), sphere_mass(p_, kLarge)};
  const double k = p_.contact.k_n;
  double expected = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 2; ++a) {
    expected = std::min(expected, verlet_stability_limit(damping_ratio(0.76)) / std::sqrt(k / m[a]));
    for (int b = a; b < 2; ++b)
      expected = std::min(expected, verlet_stability_limit(damping_ratio(0.58)) /
                                        std::sqrt(k / effective_mass(m[a], m[b])));
  }
  EXPECT_NEAR(normal_.max_dt, expected, 1e-12 * expected);
  EXPECT_NEAR(normal_.value / normal_.limit, p_.numerics.dt / expected, 1e-12);  // value scales with dt
}

// 2 / sqrt(3.5 k_s / m) for the lightest species (rotation makes the tangential mass 2/7 m).
TEST_F(StabilityLimits, WallSpringMaxDtIsTwoOverTheLightestSpheresSpringFrequency) {
  const double k_s = p_.contact.k_s_ratio * p_.contact.k_n;
  const double expected = 2.0 / std::sqrt(3.5 * k_s / sphere_mass(p_, kSmall));
  EXPECT_NEAR(spring_.max_dt, expected, 1e-12 * expected);
  EXPECT_NEAR(spring_.value, 2.0 * p_.numerics.dt / expected, 1e-12);
}

// gamma_s dt / ((2/7) m_eff) < 2, worst for the lightest pair (small-small): gamma_s / m_eff
// grows as m_eff^-1/2. max_dt = (4/7) m_eff / gamma_s.
TEST_F(StabilityLimits, ViscousTangentialMaxDtIsSetByTheLightestPair) {
  const double m_eff = 0.5 * sphere_mass(p_, kSmall);
  const double gamma_s = p_.contact.gamma_s_ratio * normal_damping(p_.contact.k_n, m_eff, p_.contact.restitution_pp);
  const double expected = (4.0 / 7.0) * m_eff / gamma_s;
  EXPECT_NEAR(viscous_.max_dt, expected, 1e-12 * expected);
  EXPECT_NEAR(viscous_.value, 2.0 * p_.numerics.dt / expected, 1e-12);
}

}  // namespace
