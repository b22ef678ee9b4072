// The stability map (docs/physics.md, "Where methods fail: the map"): find_failure_point
// bisects the steps per contact N at which a drum blows up. Where the failure point is known
// analytically it must be found there: a drum whose every contact is a persistent damped
// particle-wall contact (a row of spheres resting on the mantle, far enough apart that no two
// can touch) fails where one such contact does, at omega0 dt = 2 (sqrt(1 + kappa^2 zeta^2) -
// kappa zeta) with omega0 = sqrt(k_n / m) and zeta of e = 0.76 (test_stability.cpp shows the
// growth of one such contact). Just past it the resting contact grows until the sphere leaves
// the wall; it then bounces with a mean restitution above 1 at this dt and blows up. A dense
// bed has no such bound to 5 %: its failure point lies 10 % beyond velocity Verlet's guard and
// depends on the probe length (`study stability`, measured in docs/physics.md).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "contact_law.h"
#include "stability_probe.h"
#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

namespace {

// Small spheres 2.5 d apart along the bottom of a 24 mm drum, at their resting overlap (each a
// little off it, so the contact's mode is excited), the drum turning at 1.5 rad/s.
SimulationState resting_row() {
  SimulationParams p;
  p.numerics.threads = 1;
  p.drum.radius = 0.012;
  p.drum.length = 0.030;
  const double d = p.scene.species[kSmall].diameter, r = 0.5 * d;
  const double rest_overlap = sphere_mass(p, kSmall) * p.drum.gravity / p.contact.k_n;
  std::vector<Body> bodies;
  for (int k = 0; k < 5; ++k) {
    const double deeper = 1.0 + 1e-3 * (k % 3 - 1);
    bodies.push_back({kSmall, Vec3(0, -(p.drum.radius - r + rest_overlap * deeper), (k - 2) * 2.5 * d)});
  }
  return make_state(p, bodies);
}

class RestingRowOfSpheres : public ::testing::TestWithParam<Integrator> {};

// Bisection to 0.5 % with probes of 50,000 steps (about 2.5 s simulated): measured failure /
// bound = 0.99-1.00 (velocity Verlet) and 0.95-0.98 (predictor Verlet, whose growth just past
// the limit is slower: 1.15 per step 2 % past it, against 1.31). 5 % is the stated bound; the
// failing side must also blow up naming a sphere at the wall.
TEST_P(RestingRowOfSpheres, FailsWithinFivePercentOfTheWallContactLimit) {
  const SimulationState start = resting_row();
  const SimulationParams& p = start.params;
  const double kappa = GetParam() == Integrator::predictor_verlet ? 2.0 : 1.0;
  const double m = sphere_mass(p, kSmall);
  const double wall_limit_dt = explicit_stability_limit(damping_ratio(p.contact.restitution_pw), kappa) /
                               std::sqrt(p.contact.k_n / m);
  // dt = t_c,min / N, t_c,min that of the small-small pair (the species present).
  const double t_c_min = contact_time(p.contact.k_n, 0.5 * m, p.contact.restitution_pp);
  const double bound_n = t_c_min / wall_limit_dt;

  FailureSearch search;
  search.n_stable = 3.0;
  search.n_failing = 1.0;
  search.resolution = 0.005;
  search.steps = 50000;
  const FailurePoint f = find_failure_point(start, GetParam(), search);
  std::printf("%s: fails below N = %.4f, stable at %.4f; the wall limit is N = %.4f (ratio %.4f)\n",
              integrator_name(GetParam()), f.n_failing, f.n_stable, bound_n, f.n_failing / bound_n);
  EXPECT_NEAR(f.n_failing / bound_n, 1.0, 0.05);
  EXPECT_NE(f.failure.find("and the drum wall"), std::string::npos) << f.failure;
  EXPECT_LT(f.n_stable / f.n_failing, 1.0 + 1.01 * search.resolution);
}

// The guard's single-contact limits in N: the row's failure lies below every one of them
// (the small-small pair kind is present, though no pair can form), so the guard refuses the
// failing N and says how far dt must come down.
TEST_P(RestingRowOfSpheres, GuardRefusesTheFailingStepWithTheLargestStableDt) {
  FailureSearch search;
  search.n_stable = 3.0;
  search.resolution = 0.02;
  search.steps = 50000;
  const FailurePoint f = find_failure_point(resting_row(), GetParam(), search);
  EXPECT_LT(f.n_failing, f.guard_steps_per_contact);
  EXPECT_NE(f.refusal.find("the largest stable dt is "), std::string::npos) << f.refusal;
  EXPECT_NE(f.refusal.find(integrator_name(GetParam())), std::string::npos) << f.refusal;
}

INSTANTIATE_TEST_SUITE_P(Integrators, RestingRowOfSpheres,
                         ::testing::Values(Integrator::velocity_verlet, Integrator::predictor_verlet),
                         [](const auto& info) { return std::string(integrator_name(info.param)); });

// Why a dense bed blows up near N = 2 (docs/physics.md, "The map"): there one collision stops
// dissipating on average. The phase-mean restitution of a head-on small-small collision (e =
// 0.58) over 200 contact phases is measured 0.96 (Verlet) / 0.97 (predictor) 3 % below and 1.04 /
// 1.03 3 % above omega0 dt = 1.595 (Verlet) and 1.615 (predictor), where the 1-D model puts 1.
TEST(CollisionsPastTheLimit, StopDissipatingOnAverageNearTwoStepsPerContact) {
  for (const Integrator integrator : {Integrator::velocity_verlet, Integrator::predictor_verlet}) {
    SimulationParams p = isolated_params();
    p.numerics.integrator = integrator;
    p.numerics.allow_unstable_dt = true;
    const double zeta = damping_ratio(p.contact.restitution_pp);
    const double at_one = integrator == Integrator::velocity_verlet ? 1.595 : 1.615;
    const auto mean_restitution = [&](double omega0_dt) {
      const double n = std::numbers::pi / (omega0_dt * std::sqrt(1.0 - zeta * zeta));
      double sum = 0.0;
      constexpr int kPhases = 200;
      for (int k = 0; k < kPhases; ++k) sum += simulate_head_on(p, kSmall, kSmall, 0.1, n, (k + 0.5) / kPhases).restitution;
      return sum / kPhases;
    };
    EXPECT_LT(mean_restitution(0.97 * at_one), 0.99) << integrator_name(integrator);
    EXPECT_GT(mean_restitution(1.03 * at_one), 1.01) << integrator_name(integrator);
  }
}

// A bracket that is not one is an error, not a made-up failure point.
TEST(StabilitySearch, RefusesABracketWhoseStableEndBlowsUp) {
  FailureSearch search;
  search.n_stable = 1.05;  // far past the wall limit (N = 1.23)
  search.n_failing = 1.0;
  search.steps = 50000;
  EXPECT_THROW(find_failure_point(resting_row(), Integrator::velocity_verlet, search), std::invalid_argument);
}

}  // namespace
