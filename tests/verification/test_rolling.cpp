// Sliding, rolling and static friction at the mantle (the wall's tangential spring k_s integral
// of the slip, truncated at mu |F_n|): a sphere launched along the axis on the resting mantle,
// and a sphere at rest on the bottom of the rotating mantle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

namespace {

// Frequency of the stuck spring: rotation makes the tangential mass 2/7 m (PHYSICS.md).
double spring_frequency(const SimulationParams& p, int species) {
  return std::sqrt(3.5 * p.contact.k_s_ratio * p.contact.k_n / sphere_mass(p, species));
}

// ---------------------------------------------------------------------------------------------
// A large sphere resting at the bottom of the resting mantle (x = 0, y = -(R - r + m g / k_n)),
// launched along +z without spin. Kinetic friction mu m g slows the centre by mu g and spins it
// up by (5/2) mu g / r, so the slip v_z - r omega_x dies at t_roll = 2 u0 / (7 mu g); angular
// momentum about the contact line, m r v_z + I omega_x, is conserved, so it then rolls at 5/7 u0.
// After sticking the spring keeps oscillating (no tangential damping) at frequency
// sqrt(3.5 k_s / m), its force swinging by mu m g: v_z swings by mu g / omega_t = 0.33 % of 5/7 u0.
struct SlidingRun {
  double u0 = 0.1;          // [m/s]
  double t_roll = 0;        // predicted
  double t_stuck = -1;      // first time the slip is below kSlipThreshold * u0 [s]
  double invariant_error = 0;  // max |v_z + (2/5) r omega_x - u0| / u0 over the run
  double mean_speed = 0;    // mean v_z over the window after sticking [m/s]
  double window_periods = 0;  // spring periods the window spans
  double dt = 0, mu_g = 0;
};
constexpr double kSlipThreshold = 1e-3;

const SlidingRun& sliding_run() {
  static const SlidingRun run = [] {
    SlidingRun out;
    SimulationParams p;
    p.numerics.threads = 1;
    const double m = sphere_mass(p, kLarge), r = sphere_radius(p, kLarge), g = p.drum.gravity;
    const double rest_overlap = m * g / p.contact.k_n;
    Simulation sim(make_state(p, {{kLarge, Vec3(0, -(p.drum.radius - r + rest_overlap), 0), Vec3(0, 0, out.u0)}}));
    out.dt = sim.constants().dt;
    out.mu_g = p.contact.mu_pw * g;
    out.t_roll = 2.0 * out.u0 / (7.0 * out.mu_g);
    const auto steps_for = [&](double t) { return static_cast<int64_t>(t / out.dt); };
    const double period = 2.0 * std::numbers::pi / spring_frequency(p, kLarge);
    const int64_t settle = steps_for(1.5 * out.t_roll), window = steps_for(40 * period);
    double sum = 0;
    for (int64_t k = 0; k < settle + window; ++k) {
      sim.step(/*omega_on=*/false);
      const SimulationState& s = sim.state();
      const double v = s.velocity[0].z(), spin = s.omega[0].x();
      if (out.t_stuck < 0 && v - r * spin < kSlipThreshold * out.u0) out.t_stuck = s.time;
      out.invariant_error = std::max(out.invariant_error, std::abs(v + 0.4 * r * spin - out.u0) / out.u0);
      if (k >= settle) sum += v;
    }
    out.mean_speed = sum / static_cast<double>(window);
    out.window_periods = window * out.dt / period;
    return out;
  }();
  return run;
}

// The slip falls at (7/2) mu g; it crosses the threshold kSlipThreshold u0 / ((7/2) mu g) early,
// and the first step below is found within one dt.
TEST(SlidingSphere, StopsSlippingAtTwoSeventhsOfLaunchSpeedOverMuG) {
  const SlidingRun& run = sliding_run();
  const double expected = run.t_roll - kSlipThreshold * run.u0 / (3.5 * run.mu_g);
  EXPECT_NEAR(run.t_stuck, expected, 1.01 * run.dt);
}

// Friction acts at the contact line; gravity and the normal force pass through it. The discrete
// updates cancel exactly (dv = -F dt / m, r domega = (5/2) F dt / m): round-off only.
TEST(SlidingSphere, ConservesAngularMomentumAboutTheContactLine) {
  EXPECT_LT(sliding_run().invariant_error, 1e-12);
}

// Averaged over 40 spring periods the 0.33 % oscillation leaves at most its amplitude / (pi * 40)
// = 3e-5 (window not an integer number of periods); measured 1e-6.
TEST(SlidingSphere, EndsRollingAtFiveSeventhsOfItsLaunchSpeed) {
  const SlidingRun& run = sliding_run();
  ASSERT_GE(run.window_periods, 39.0);
  EXPECT_NEAR(run.mean_speed, 5.0 / 7.0 * run.u0, 3e-5 * run.u0);
}

// ---------------------------------------------------------------------------------------------
// A large sphere at rest on the bottom of the mantle when the drum starts (Omega = 1.5 rad/s).
// The wall slides under it at Omega R; friction mu m g drags and spins it until the slip
// vanishes at t = 2 Omega R / (7 mu g) (3.1 ms). From then on static friction holds: the
// contact point moves with the wall, (R - r) phi' + r omega_z = Omega R, with phi the angle of
// the centre from the bottom. There is no steady state "at rest": with no rolling resistance and
// no tangential damping the sphere rocks as a rolling pendulum about the bottom,
// (7/5) (R - r) phi'' = -g sin phi, with period T = 2 pi sqrt(7 (R - r) / (5 g)) (0.434 s), and
// spins at Omega R / r only on average (rolling in place), by +-30 % at the amplitude reached.
struct RotatingRun {
  double t_stuck_expected = 0;
  double t_stuck = -1;             // first time |slip| < 1 % of Omega R [s]
  double max_slip_after = 0;       // max |slip| from 1.5 t_stuck on [m/s]
  double slip_amplitude = 0;       // 3.5 mu g / omega_t: the stuck spring's slip oscillation
  std::vector<double> crossings;   // times phi crosses 0, from the first downward crossing on [s]
  double mean_spin = 0;            // mean omega_z between the first two of them (half a period)
  double max_angle = 0;            // max |phi| [rad]
  double period_expected = 0, spin_expected = 0, dt = 0;
};

const RotatingRun& rotating_run() {
  static const RotatingRun run = [] {
    RotatingRun out;
    SimulationParams p;
    p.numerics.threads = 1;
    p.numerics.steps_per_contact = 10;  // accurate enough: the physics here is slow
    const double m = sphere_mass(p, kLarge), r = sphere_radius(p, kLarge), g = p.drum.gravity;
    const double drum_radius = p.drum.radius, omega = p.drum.omega, mu = p.contact.mu_pw;
    Simulation sim(make_state(p, {{kLarge, Vec3(0, -(drum_radius - r + m * g / p.contact.k_n), 0)}}));
    out.dt = sim.constants().dt;
    out.t_stuck_expected = 2.0 * omega * drum_radius / (7.0 * mu * g);
    out.slip_amplitude = 3.5 * mu * g / spring_frequency(p, kLarge);
    out.period_expected = 2.0 * std::numbers::pi * std::sqrt(7.0 * (drum_radius - r) / (5.0 * g));
    out.spin_expected = omega * drum_radius / r;
    const int64_t steps = static_cast<int64_t>(1.1 * out.period_expected / out.dt);
    double previous_angle = 0, spin_sum = 0;
    int64_t spin_count = 0;
    for (int64_t k = 0; k < steps; ++k) {
      sim.step(/*omega_on=*/true);
      const SimulationState& s = sim.state();
      const Vec3 x = s.position[0], v = s.velocity[0], w = s.omega[0];
      const double rp = std::hypot(x.x(), x.y());
      const Vec3 normal(-x.x() / rp, -x.y() / rp, 0.0);  // from the wall into the sphere
      const Vec3 contact = x * (drum_radius / rp);
      const Vec3 wall_velocity(-omega * contact.y(), omega * contact.x(), 0.0);
      Vec3 slip = v - r * w.cross(normal) - wall_velocity;
      slip -= slip.dot(normal) * normal;
      const double angle = std::atan2(x.x(), -x.y());
      if (out.t_stuck < 0 && slip.norm() < 0.01 * omega * drum_radius) out.t_stuck = s.time;
      if (out.t_stuck > 0 && s.time > 1.5 * out.t_stuck) out.max_slip_after = std::max(out.max_slip_after, slip.norm());
      // phi leaves 0 upward at t = 0; count crossings from the first one downward (t ~ T / 2).
      const bool crossed = (previous_angle > 0 && angle <= 0 && out.crossings.empty()) ||
                           (previous_angle < 0 && angle >= 0 && out.crossings.size() == 1);
      if (crossed) out.crossings.push_back(s.time - out.dt * angle / (angle - previous_angle));
      if (out.crossings.size() == 1) {
        spin_sum += w.z();
        ++spin_count;
      }
      out.max_angle = std::max(out.max_angle, std::abs(angle));
      previous_angle = angle;
    }
    out.mean_spin = spin_count > 0 ? spin_sum / static_cast<double>(spin_count) : 0.0;
    return out;
  }();
  return run;
}

// Kinetic phase as for the sliding sphere (the slip falls linearly at (7/2) mu g), so the 1 %
// threshold is met at 99 % of t_stuck; found within a step, plus one for the first step's
// partial kick.
TEST(SphereOnRotatingMantle, StopsSlippingAfterTwoOmegaROverSevenMuG) {
  const RotatingRun& run = rotating_run();
  EXPECT_NEAR(run.t_stuck, 0.99 * run.t_stuck_expected, 2.0 * run.dt);
}

// Static friction holds from then on: the only slip left is the stuck spring's undamped
// oscillation, whose force swings by mu m g (loaded at the Coulomb limit when it stuck), i.e. a
// slip speed of 3.5 mu g / omega_t = 8.2e-4 m/s (1.6 % of Omega R); measured 8.18e-4. 5 % covers
// the discrete oscillator's amplitude error, O((omega_t dt)^2 / 8) = 0.6 % here.
TEST(SphereOnRotatingMantle, StaticFrictionHoldsAfterTheSpinUp) {
  const RotatingRun& run = rotating_run();
  ASSERT_GT(run.t_stuck, 0.0);
  EXPECT_LT(run.max_slip_after, 1.05 * run.slip_amplitude);
}

// Between two zero crossings of phi (half a rocking period) phi returns to its value, so the
// no-slip constraint gives a mean spin of exactly Omega R / r; the window edges (one step) and the micro-slip (zero mean) leave
// a few 1e-6; measured 2e-6.
TEST(SphereOnRotatingMantle, SpinsAtOmegaROverROnAverage) {
  const RotatingRun& run = rotating_run();
  ASSERT_EQ(run.crossings.size(), 2u);
  EXPECT_NEAR(run.mean_spin, run.spin_expected, 1e-5 * run.spin_expected);
}

// Rolling-pendulum period with the finite-amplitude correction (1 + phi_max^2 / 16); a sphere
// sliding without friction would rock with sqrt(5/7) of this period. The correction is 6e-5
// here; what remains (soft contact, dt, next order in amplitude) measured 6e-7.
TEST(SphereOnRotatingMantle, RocksAboutTheBottomWithTheRollingPendulumPeriod) {
  const RotatingRun& run = rotating_run();
  ASSERT_EQ(run.crossings.size(), 2u);
  const double period = 2.0 * (run.crossings[1] - run.crossings[0]);  // successive zeros: T / 2
  const double expected = run.period_expected * (1.0 + run.max_angle * run.max_angle / 16.0);
  EXPECT_NEAR(period, expected, 5e-6 * expected);
}

}  // namespace
