// Predictor Verlet (numerics.integrator = "predictor_verlet", docs/physics.md "Time
// integration"): velocity Verlet's positions, with the velocity-dependent forces evaluated at the
// predicted full-step velocity v* = v_n + dt a_n instead of the half-step one. The claim is
// second order in dt where velocity Verlet is first: restitution and contact time of normal
// impacts (the seed's unclipped dashpot), and the slip decay of the viscous tangential law,
// against the closed forms of the linear spring-dashpot. The order is fitted over N (steps per
// contact) by least squares of log(error) against log(N).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "contact_law.h"
#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

namespace {

// N from 20 up: below it the wall impact's error still depends on the contact phase (0.41 / N
// worst case at N = 10 and 14, measured), above it the second-order term rules everywhere.
const std::vector<double> kStepsPerContact = {20, 30, 50, 100, 200};
constexpr int kPhases = 20;            // contact onsets spread evenly over one step
constexpr double kApproachSpeed = 0.1;  // [m/s]; the linear law makes e independent of it
double phase(int k) { return (k + 0.5) / kPhases; }

// Least-squares slope of log(error) against log(N), with the sign that makes it the order.
double fitted_order(const std::vector<double>& n, const std::vector<double>& error) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const double x = std::log(n[i]), y = std::log(error[i]);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double k = static_cast<double>(n.size());
  return -(k * sxy - sx * sy) / (k * sxx - sx * sx);
}

SimulationParams predictor_params() {
  SimulationParams p = isolated_params();
  p.numerics.integrator = Integrator::predictor_verlet;
  return p;
}

struct ImpactCase {
  const char* name;
  bool wall;
  int species_a, species_b;  // species_b unused for a wall
  double small_density;      // [kg/m^3]
};

// Worst case over the contact phase of |e_measured / e - 1| and |t_measured / t_c - 1|, per N.
struct Errors {
  std::vector<double> restitution, contact_time;
};

Errors impact_errors(const ImpactCase& c) {
  SimulationParams p = predictor_params();
  p.scene.species[kSmall].density = c.small_density;
  const double m_a = sphere_mass(p, c.species_a);
  const double e = c.wall ? p.contact.restitution_pw : p.contact.restitution_pp;
  const double m_eff = c.wall ? m_a : effective_mass(m_a, sphere_mass(p, c.species_b));
  const double t_c = contact_time(p.contact.k_n, m_eff, e);
  Errors out;
  for (double n : kStepsPerContact) {
    double worst_e = 0, worst_t = 0;
    for (int k = 0; k < kPhases; ++k) {
      const ImpactResult r = c.wall ? simulate_wall_impact(p, c.species_a, Wall::cap, kApproachSpeed, 0.0, n, phase(k))
                                    : simulate_head_on(p, c.species_a, c.species_b, kApproachSpeed, n, phase(k));
      worst_e = std::max(worst_e, std::abs(r.restitution / e - 1.0));
      worst_t = std::max(worst_t, std::abs(r.contact_time / t_c - 1.0));
    }
    out.restitution.push_back(worst_e);
    out.contact_time.push_back(worst_t);
  }
  return out;
}

class PredictorImpact : public ::testing::TestWithParam<ImpactCase> {};

// Measured: the worst case over the phase is 3.33 / N^2 at N = 20 falling to 3.14 / N^2 at
// N = 200 for every pair kind (e = 0.58), 1.70 to 1.58 / N^2 for the walls (e = 0.76); fitted
// orders 2.00-2.03. [1.9, 2.1] rejects
// velocity Verlet's first order (0.66 / N here) and anything of third order.
TEST_P(PredictorImpact, RestitutionErrorFallsAtSecondOrderInDt) {
  const Errors err = impact_errors(GetParam());
  const double order = fitted_order(kStepsPerContact, err.restitution);
  EXPECT_GT(order, 1.9);
  EXPECT_LT(order, 2.1);
}

// The error itself, worst case over the phase, against the measured coefficients with 5 % to
// spare: 3.5 / N^2 for pairs, 1.8 / N^2 for walls (0.83 % and 0.42 % at the default N = 20,
// where velocity Verlet's worst case is 3.5 % and 2.3 %).
TEST_P(PredictorImpact, RestitutionErrorStaysWithinTheSecondOrderBound) {
  const Errors err = impact_errors(GetParam());
  const double a = GetParam().wall ? 1.8 : 3.5;
  for (std::size_t i = 0; i < kStepsPerContact.size(); ++i)
    EXPECT_LT(err.restitution[i], a / (kStepsPerContact[i] * kStepsPerContact[i]))
        << "steps_per_contact " << kStepsPerContact[i];
}

// The contact time too (velocity Verlet: 0.27 / N short for pairs, first order). Measured
// fitted orders 2.3-2.5 over this range (the N^-3 term still shows at N = 20): > 1.8 rejects
// first order.
TEST_P(PredictorImpact, ContactTimeErrorFallsAtLeastAtSecondOrder) {
  const Errors err = impact_errors(GetParam());
  EXPECT_GT(fitted_order(kStepsPerContact, err.contact_time), 1.8);
  EXPECT_LT(err.contact_time.front(), 1e-3) << "at N = 20";  // measured 3.3e-4 (pairs), 9.1e-4 (walls)
}

INSTANTIATE_TEST_SUITE_P(Contacts, PredictorImpact,
                         ::testing::Values(ImpactCase{"SmallSmall", false, kSmall, kSmall, 1300.0},
                                           ImpactCase{"SmallLarge", false, kSmall, kLarge, 1300.0},
                                           ImpactCase{"LargeLarge", false, kLarge, kLarge, 1300.0},
                                           ImpactCase{"LightSmallLarge", false, kSmall, kLarge, 325.0},
                                           ImpactCase{"SmallOnWall", true, kSmall, kSmall, 1300.0},
                                           ImpactCase{"LargeOnWall", true, kLarge, kLarge, 1300.0}),
                         [](const auto& info) { return std::string(info.param.name); });

// ---------------------------------------------------------------------------------------------
// The viscous tangential law, F_t = -gamma_s v_t, on the wall (contact.wall_friction =
// "viscous"; the same law as between spheres, without the tilt of a pair's line of centres that
// would blur the measurement). With the Coulomb cap out of reach (mu = 1e6) the slip obeys
// d(slip)/dt = -lambda slip while the contact lasts, lambda = gamma_s / m_t with the tangential
// mass m_t = 2/7 m (rotation) or m (contact.rotation = false), so after the contact
//   slip_out = slip_in exp(-lambda t_c),   t_c = pi / (omega0 sqrt(1 - zeta^2)).
// A large sphere on the high cap, normal speed 0.1 m/s, tangential 1 mm/s along x.
double slip_ratio_error(Integrator integrator, bool rotation, double n) {
  SimulationParams p = isolated_params();
  p.numerics.integrator = integrator;
  p.contact.wall_friction = WallFriction::viscous;
  p.contact.rotation = rotation;
  p.contact.mu_pw = 1e6;
  const double m = sphere_mass(p, kLarge), r = sphere_radius(p, kLarge);
  const double gamma_s = p.contact.gamma_s_ratio * normal_damping(p.contact.k_n, m, p.contact.restitution_pw);
  const double lambda = gamma_s / ((rotation ? 2.0 / 7.0 : 1.0) * m);
  const double expected = std::exp(-lambda * contact_time(p.contact.k_n, m, p.contact.restitution_pw));
  const double v_t = 1e-3;
  const ImpactResult out = simulate_wall_impact(p, kLarge, Wall::cap, kApproachSpeed, v_t, n);
  // Slip at the contact point: v - r (w x n), n = -z from the high cap into the sphere.
  const double slip = (out.velocity[0] - r * out.omega[0].cross(Vec3(0, 0, -1))).x();
  return slip / (v_t * expected) - 1.0;
}

struct SlipCase {
  const char* name;
  Integrator integrator;
  bool rotation;
  double order;            // claimed
  double coefficient;      // |error| < coefficient / N^order, measured with 5 % to spare
};

class ViscousWallSlip : public ::testing::TestWithParam<SlipCase> {};

// Measured (N = 20 ... 200): velocity Verlet 1.85 / N (rotation) and 0.151 / N (none), predictor
// Verlet 1.11 / N^2 and 0.082 / N^2; the fitted orders lie within 0.01 of 1 and 2. The closed
// form is exact for the continuous law, so the error is the integrator's alone: +-0.1 on the
// order separates first from second order.
TEST_P(ViscousWallSlip, SlipDecaysAsTheClosedFormWithTheIntegratorsOrder) {
  const SlipCase& c = GetParam();
  std::vector<double> error;
  for (double n : kStepsPerContact) error.push_back(std::abs(slip_ratio_error(c.integrator, c.rotation, n)));
  const double order = fitted_order(kStepsPerContact, error);
  EXPECT_NEAR(order, c.order, 0.1);
  for (std::size_t i = 0; i < kStepsPerContact.size(); ++i)
    EXPECT_LT(error[i], c.coefficient / std::pow(kStepsPerContact[i], c.order))
        << "steps_per_contact " << kStepsPerContact[i];
}

INSTANTIATE_TEST_SUITE_P(
    Integrators, ViscousWallSlip,
    ::testing::Values(SlipCase{"VelocityVerletRolling", Integrator::velocity_verlet, true, 1.0, 1.95},
                      SlipCase{"VelocityVerletWithoutRotation", Integrator::velocity_verlet, false, 1.0, 0.16},
                      SlipCase{"PredictorVerletRolling", Integrator::predictor_verlet, true, 2.0, 1.17},
                      SlipCase{"PredictorVerletWithoutRotation", Integrator::predictor_verlet, false, 2.0, 0.087}),
    [](const auto& info) { return std::string(info.param.name); });

// ---------------------------------------------------------------------------------------------
// The same law between two spheres of unequal radius and mass (a small sphere of twice the
// large one's density on a large one), below the Coulomb cap (mu_pp = 1e6), with gamma_s =
// gamma_n / 2. With the contact normal n fixed, the slip at the contact point
// s = v_a - v_b - (r_a w_a + r_b w_b) x n changes, under the tangential force F_t on a (and
// -F_t on b, with the torques -r_a n x F_t and -r_b n x F_t), as
//   ds/dt = F_t / m_a + F_t / m_b + (r_a^2 / I_a + r_b^2 / I_b) (n x F_t) x n
//         = -gamma_s s / m_t,   1 / m_t = 1 / m_a + 1 / m_b + r_a^2 / I_a + r_b^2 / I_b,
// ((n x F_t) x n = F_t for a tangential F_t), so s_out = s_in exp(-lambda t_c), lambda =
// gamma_s / m_t, while the spheres overlap (t_c of the pair, the unclipped dashpot). With I =
// 2/5 m r^2 the radii drop out of m_t (= 2/7 m_eff; m_eff without rotation), but not out of
// the slip: the contact point lies r_a from one centre and r_b from the other, so a slip made
// of spins of both spheres decays as the closed form only if each radius multiplies its own
// spin. The slip is given as a relative tangential velocity of the centres and as spins of
// both spheres (about y and z, each its own), in two tangential directions.
// The closed form holds for a fixed normal; the normal turns here by the relative tangential
// displacement over r_a + r_b, which leaks a part of at most delta_max / (r_a + r_b) (1e-6) of
// the normal velocity into the slip. The speeds are kept low (1e-4 m/s normal) for that:
// measured, a ten times lower normal speed moves the smallest errors below, predictor Verlet's
// at N = 200, by 4e-8 of 2.0e-6 (without rotation) and 2e-7 of 2.7e-5 (rolling), the others
// by less than 0.1 %.
double pair_slip_error(Integrator integrator, bool rotation, double steps_per_contact) {
  SimulationParams p = isolated_params();
  p.numerics.integrator = integrator;
  p.contact.rotation = rotation;
  p.contact.mu_pp = 1e6;
  p.contact.gamma_s_ratio = 0.5;  // not 1, so that gamma_s and gamma_n cannot stand in for each other
  p.scene.species[kSmall].density = 2.0 * p.scene.species[kLarge].density;
  const int a = kSmall, b = kLarge;
  const double m_a = sphere_mass(p, a), m_b = sphere_mass(p, b);
  const double r_a = sphere_radius(p, a), r_b = sphere_radius(p, b);
  const double m_eff = effective_mass(m_a, m_b);
  const double e = p.contact.restitution_pp;
  const double t_c = contact_time(p.contact.k_n, m_eff, e);
  const double gamma_s = p.contact.gamma_s_ratio * normal_damping(p.contact.k_n, m_eff, e);
  const double i_a = 0.4 * m_a * r_a * r_a, i_b = 0.4 * m_b * r_b * r_b;
  const double inv_m_t = 1.0 / m_a + 1.0 / m_b + (rotation ? r_a * r_a / i_a + r_b * r_b / i_b : 0.0);
  const double decay = std::exp(-gamma_s * inv_m_t * t_c);
  const double dt = t_c / steps_per_contact;
  p.numerics.dt = dt;
  // Centre-of-mass frame: a at -x moving +x, b at +x moving -x; first overlap half a step after
  // the third step boundary. Relative tangential velocity (0, 4, -3) um/s; spins such that
  // r |w| is of the same size.
  constexpr double v_n = 1e-4;
  const double gap0 = v_n * dt * 2.5;
  const Vec3 v_t(0.0, 4e-6, -3e-6);
  const Vec3 w_a = rotation ? Vec3(0.0, 2e-6 / r_a, 5e-6 / r_a) : Vec3::Zero();
  const Vec3 w_b = rotation ? Vec3(0.0, -6e-6 / r_b, 1e-6 / r_b) : Vec3::Zero();
  const double share_a = m_b / (m_a + m_b), share_b = m_a / (m_a + m_b);
  const Body body_a{a, Vec3(-r_a - share_a * gap0, 0, 0), Vec3(share_a * v_n, 0, 0) + share_a * v_t, w_a};
  const Body body_b{b, Vec3(r_b + share_b * gap0, 0, 0), Vec3(-share_b * v_n, 0, 0) - share_b * v_t, w_b};
  Simulation sim(make_state(p, {body_a, body_b}));
  // Tangential slip at the contact point, with the normal of the current positions.
  const auto slip = [&](const SimulationState& s) {
    const std::size_t ia = index_of(s, 0), ib = index_of(s, 1);
    const Vec3 nrm = (s.position[ia] - s.position[ib]).normalized();  // from b to a
    const Vec3 rel = s.velocity[ia] - s.velocity[ib] - (r_a * s.omega[ia] + r_b * s.omega[ib]).cross(nrm);
    return Vec3(rel - rel.dot(nrm) * nrm);
  };
  const auto gap = [&](const SimulationState& s) {
    return (s.position[index_of(s, 0)] - s.position[index_of(s, 1)]).norm() - r_a - r_b;
  };
  const Vec3 slip_in = slip(sim.state());
  bool touched = false;
  for (int k = 0; k < 10 * steps_per_contact + 100; ++k) {
    sim.step(/*omega_on=*/false);
    const double g = gap(sim.state());
    touched = touched || g < 0.0;
    if (touched && g > 0.0) return (slip(sim.state()) - decay * slip_in).norm() / (decay * slip_in.norm());
  }
  throw std::runtime_error("pair_slip_error: the contact did not end within the step budget");
}

class ViscousPairSlip : public ::testing::TestWithParam<SlipCase> {};

// Measured (N = 20 ... 200): velocity Verlet 1.82-1.85 / N (rotation) and 0.149-0.151 / N
// (none), predictor Verlet 1.06-1.07 / N^2 and 0.080-0.084 / N^2; fitted orders 1.007, 1.006,
// 1.998 and 2.020. The bounds are the largest coefficient with 5 % to spare. The closed form is
// exact for the continuous law on a fixed normal, so the error is the integrator's alone (the
// turn of the normal, above, is far smaller): +-0.1 on the order separates first from second
// order. A slip made with r_a in the place of r_b, or with gamma_n for gamma_s, decays by
// another exponent: an error of order one at every N.
TEST_P(ViscousPairSlip, SlipDecaysAsTheClosedFormWithTheIntegratorsOrder) {
  const SlipCase& c = GetParam();
  std::vector<double> error;
  for (double n : kStepsPerContact) error.push_back(pair_slip_error(c.integrator, c.rotation, n));
  for (std::size_t i = 0; i < error.size(); ++i)
    std::printf("[ %s ] N = %g: |slip / closed form - 1| = %.4g (x N^%g = %.4g)\n", c.name, kStepsPerContact[i],
                error[i], c.order, error[i] * std::pow(kStepsPerContact[i], c.order));
  const double order = fitted_order(kStepsPerContact, error);
  std::printf("[ %s ] fitted order %.3f\n", c.name, order);
  EXPECT_NEAR(order, c.order, 0.1);
  for (std::size_t i = 0; i < kStepsPerContact.size(); ++i)
    EXPECT_LT(error[i], c.coefficient / std::pow(kStepsPerContact[i], c.order))
        << "steps_per_contact " << kStepsPerContact[i];
}

INSTANTIATE_TEST_SUITE_P(
    Integrators, ViscousPairSlip,
    ::testing::Values(SlipCase{"VelocityVerletRolling", Integrator::velocity_verlet, true, 1.0, 1.95},
                      SlipCase{"VelocityVerletWithoutRotation", Integrator::velocity_verlet, false, 1.0, 0.16},
                      SlipCase{"PredictorVerletRolling", Integrator::predictor_verlet, true, 2.0, 1.12},
                      SlipCase{"PredictorVerletWithoutRotation", Integrator::predictor_verlet, false, 2.0, 0.088}),
    [](const auto& info) { return std::string(info.param.name); });

}  // namespace
