// Normal impacts against the closed forms of the linear spring-dashpot (PHYSICS.md, "Closed
// forms"): restitution e and contact time t_c of particle-particle (e = 0.58) and particle-wall
// (e = 0.76) collisions, their first-order convergence in dt, and the clipped-dashpot variant.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "contact_law.h"
#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

namespace {

const std::vector<double> kStepsPerContact = {10, 20, 50, 200};
constexpr int kPhases = 20;                   // contact onsets spread evenly over one step
constexpr double kApproachSpeed = 0.1;        // [m/s]; the linear law makes e independent of it
double phase(int k) { return (k + 0.5) / kPhases; }

// a / N + b / N^2: first-order error with the second-order term that shows at N = 10.
double first_order_bound(double a, double b, double n) { return a / n + b / (n * n); }

struct PairCase {
  const char* name;
  int species_a, species_b;
  double small_density;  // [kg/m^3]
  Integrator integrator;
};

SimulationParams pair_params(const PairCase& c) {
  SimulationParams p = isolated_params();
  p.scene.species[kSmall].density = c.small_density;
  p.numerics.integrator = c.integrator;
  return p;
}

double pair_contact_time(const SimulationParams& p, int a, int b) {
  return contact_time(p.contact.k_n, effective_mass(sphere_mass(p, a), sphere_mass(p, b)), p.contact.restitution_pp);
}

class HeadOnCollision : public ::testing::TestWithParam<PairCase> {};

// Worst case over the contact phase of the relative restitution error: 0.66 / N to first order
// at e = 0.58 (PHYSICS.md); measured 0.65 / N at N = 1000 and 0.78 / N at N = 10, so the bound
// 0.7 / N + 1.5 / N^2 holds at every N with a few per cent to spare.
TEST_P(HeadOnCollision, RestitutionStaysWithinTheFirstOrderErrorBound) {
  const PairCase& c = GetParam();
  const SimulationParams p = pair_params(c);
  const double e = p.contact.restitution_pp;
  for (double n : kStepsPerContact) {
    for (int k = 0; k < kPhases; ++k) {
      const ImpactResult r = simulate_head_on(p, c.species_a, c.species_b, kApproachSpeed, n, phase(k));
      EXPECT_NEAR(r.restitution, e, e * first_order_bound(0.7, 1.5, n)) << "steps_per_contact " << n << ", phase "
                                                                          << phase(k);
    }
  }
}

// The phase-mean error falls as dt: the observed order between successive N is 1.02 to 1.07;
// [0.9, 1.2] rejects both an O(1) bias (order 0) and a second-order scheme (order 2).
TEST_P(HeadOnCollision, RestitutionErrorShrinksInProportionToDt) {
  const PairCase& c = GetParam();
  const SimulationParams p = pair_params(c);
  std::vector<double> mean_error;
  for (double n : kStepsPerContact) {
    double sum = 0.0;
    for (int k = 0; k < kPhases; ++k)
      sum += std::abs(simulate_head_on(p, c.species_a, c.species_b, kApproachSpeed, n, phase(k)).restitution -
                      p.contact.restitution_pp);
    mean_error.push_back(sum / kPhases);
  }
  for (std::size_t i = 1; i < kStepsPerContact.size(); ++i) {
    const double order = std::log(mean_error[i - 1] / mean_error[i]) / std::log(kStepsPerContact[i] / kStepsPerContact[i - 1]);
    EXPECT_GT(order, 0.9) << "between N = " << kStepsPerContact[i - 1] << " and " << kStepsPerContact[i];
    EXPECT_LT(order, 1.2) << "between N = " << kStepsPerContact[i - 1] << " and " << kStepsPerContact[i];
  }
}

// t_c = pi / (omega0 sqrt(1 - zeta^2)), measured as the time the spheres overlap (free flights
// before and after extrapolated to zero gap). The discrete contact is shorter by 0.265 / N
// (first order: the dashpot sees the half-step velocity), 0.33 / N at N = 10.
TEST_P(HeadOnCollision, ContactTimeMatchesTheClosedForm) {
  const PairCase& c = GetParam();
  const SimulationParams p = pair_params(c);
  const double t_c = pair_contact_time(p, c.species_a, c.species_b);
  for (double n : kStepsPerContact) {
    for (int k = 0; k < kPhases; ++k) {
      const ImpactResult r = simulate_head_on(p, c.species_a, c.species_b, kApproachSpeed, n, phase(k));
      EXPECT_NEAR(r.contact_time, t_c, t_c * first_order_bound(0.3, 0.5, n)) << "steps_per_contact " << n
                                                                               << ", phase " << phase(k);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    PairKinds, HeadOnCollision,
    ::testing::Values(PairCase{"SmallSmall", kSmall, kSmall, 1300.0, Integrator::velocity_verlet},
                      PairCase{"SmallLarge", kSmall, kLarge, 1300.0, Integrator::velocity_verlet},
                      PairCase{"LargeLarge", kLarge, kLarge, 1300.0, Integrator::velocity_verlet},
                      PairCase{"LightSmallLarge", kSmall, kLarge, 325.0, Integrator::velocity_verlet}),
    [](const auto& info) { return std::string(info.param.name); });

// Momentum balance of the unequal pair: the centre of mass stays at rest through the contact.
TEST(HeadOnCollision, UnequalPairKeepsTheCentreOfMassAtRest) {
  const SimulationParams p = isolated_params();
  const ImpactResult r = simulate_head_on(p, kSmall, kLarge, kApproachSpeed, 50);
  const double m_a = sphere_mass(p, kSmall), m_b = sphere_mass(p, kLarge);
  const double momentum = m_a * r.velocity[0].x() + m_b * r.velocity[1].x();
  // Pair forces are equal and opposite: round-off only (1e-12 of the momentum of either body).
  EXPECT_NEAR(momentum, 0.0, 1e-12 * m_a * kApproachSpeed);
}

// PHYSICS.md: "If the engine clips F_n at zero, the realised e is higher (0.616 for a target of
// 0.58)". Analytically the contact then ends at omega_d t = pi - 2 asin(zeta), where the
// separation speed peaks: e exp(2 zeta asin(zeta) / sqrt(1 - zeta^2)) = 0.615581 at e = 0.58.
TEST(ClippedDashpot, ClosedFormGivesRestitution0616ForTarget058) {
  EXPECT_NEAR(clipped_restitution(0.58), 0.616, 5e-4);  // 0.615581: the brief quotes 3 digits
}

// Measured at N = 2000: the first-order error of the clipped contact is 0.075 / N (0.3 / N is a
// bound with margin), far below the 0.036 gap between clipped and unclipped e.
TEST(ClippedDashpot, HeadOnCollisionRealisesTheClippedRestitution) {
  SimulationParams p = isolated_params();
  p.contact.clip_attraction = true;
  const double n = 2000;
  const double e_clip = clipped_restitution(p.contact.restitution_pp);
  EXPECT_NEAR(simulate_head_on(p, kLarge, kLarge, kApproachSpeed, n).restitution, e_clip, e_clip * 0.3 / n);
}

TEST(ClippedDashpot, WallImpactRealisesTheClippedRestitution) {
  SimulationParams p = isolated_params();
  p.contact.clip_attraction = true;
  const double n = 2000;
  const double e_clip = clipped_restitution(p.contact.restitution_pw);  // 0.771658 for 0.76
  EXPECT_NEAR(simulate_wall_impact(p, kLarge, Wall::cap, kApproachSpeed, 0.0, n).restitution, e_clip,
              e_clip * 0.3 / n);  // as for the pair: first-order error well inside 0.3 / N
}

struct WallCase {
  const char* name;
  int species;
  Wall wall;
};

class WallNormalImpact : public ::testing::TestWithParam<WallCase> {};

// Worst case over the phase at e = 0.76: 0.44 / N (measured, N = 1000), 0.48 / N at N = 10.
TEST_P(WallNormalImpact, RestitutionStaysWithinTheFirstOrderErrorBound) {
  const WallCase& c = GetParam();
  const SimulationParams p = isolated_params();
  const double e = p.contact.restitution_pw;
  for (double n : kStepsPerContact) {
    for (int k = 0; k < kPhases; ++k) {
      const ImpactResult r = simulate_wall_impact(p, c.species, c.wall, kApproachSpeed, 0.0, n, phase(k));
      EXPECT_NEAR(r.restitution, e, e * first_order_bound(0.5, 1.5, n)) << "steps_per_contact " << n << ", phase "
                                                                          << phase(k);
    }
  }
}

// Wall: m_eff = m. The discrete contact is shorter by 0.137 / N (0.186 / N at N = 10).
TEST_P(WallNormalImpact, ContactTimeMatchesTheClosedForm) {
  const WallCase& c = GetParam();
  const SimulationParams p = isolated_params();
  const double t_c = contact_time(p.contact.k_n, sphere_mass(p, c.species), p.contact.restitution_pw);
  for (double n : kStepsPerContact) {
    for (int k = 0; k < kPhases; ++k) {
      const ImpactResult r = simulate_wall_impact(p, c.species, c.wall, kApproachSpeed, 0.0, n, phase(k));
      EXPECT_NEAR(r.contact_time, t_c, t_c * first_order_bound(0.16, 0.5, n)) << "steps_per_contact " << n
                                                                                << ", phase " << phase(k);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Walls, WallNormalImpact,
                         ::testing::Values(WallCase{"SmallOnCap", kSmall, Wall::cap},
                                           WallCase{"LargeOnCap", kLarge, Wall::cap},
                                           WallCase{"SmallOnMantle", kSmall, Wall::mantle},
                                           WallCase{"LargeOnMantle", kLarge, Wall::mantle}),
                         [](const auto& info) { return std::string(info.param.name); });

// The closed forms themselves against the numbers PHYSICS.md quotes (K_n = 8000 N/m).
TEST(ClosedForms, RestitutionFollowsFromDampingAndContactTime) {
  const double k = 8000.0, m = 1e-5, e = 0.58;
  const double gamma = normal_damping(k, m, e);
  const double t_c = contact_time(k, m, e);
  EXPECT_NEAR(std::exp(-gamma * t_c / (2.0 * m)), e, 1e-12);  // algebraic identity: round-off only
}

TEST(ClosedForms, ContactTimesMatchThePhysicsBrief) {
  SimulationParams p;
  const double m_s = sphere_mass(p, kSmall), m_l = sphere_mass(p, kLarge);
  const auto t_c = [&](double a, double b) { return contact_time(8000.0, effective_mass(a, b), 0.58); };
  // The brief rounds to 2-3 significant digits: half a unit of the last digit.
  EXPECT_NEAR(t_c(m_l, m_l), 1.08e-4, 0.005e-4);
  EXPECT_NEAR(t_c(m_s, m_l), 7.3e-5, 0.05e-5);
  EXPECT_NEAR(t_c(m_s, m_s), 5.9e-5, 0.05e-5);
  EXPECT_NEAR(t_c(0.25 * m_s, 0.25 * m_s), 2.9e-5, 0.05e-5);
}

TEST(ClosedForms, VerletStabilityLimitsMatchThePhysicsBrief) {
  EXPECT_NEAR(verlet_stability_limit(damping_ratio(0.58)), 1.687, 5e-4);  // quoted to 3 decimals
  EXPECT_NEAR(verlet_stability_limit(damping_ratio(0.76)), 1.834, 5e-4);
}

}  // namespace
