// Oblique impacts in gross sliding (the Coulomb cap binds for the whole contact): the tangential
// impulse is mu times the integral of |F_n|, so (LAMMPS's analytic-model tests)
//   v_t' = v_t - mu J v_n,   omega' = (5/2) mu J v_n / r,
// with J = integral |F_n| dt / (m_eff v_n). With a clipped dashpot F_n >= 0 and J = 1 + e (e the
// realised, clipped restitution). With the seed's unclipped dashpot F_n turns negative near the
// end of the contact while the cap mu |F_n| keeps resisting the slip, so
//   J = (1 + e) + 2 (e_clip - e)   (1.7833 instead of 1.76 at e = 0.76, 1.6512 instead of 1.58
// at e = 0.58): the textbook mu (1 + e) is 1.3 % (wall) and 4.5 % (pair) short.
// Gross sliding needs the final slip to keep its sign: v_t > (7/2) mu J v_n (here 2 v_n > 0.62 v_n).
#include <gtest/gtest.h>

#include <string>

#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

namespace {

constexpr double kMu = 0.1;
constexpr double kNormalSpeed = 0.1;       // [m/s]
constexpr double kTangentialSpeed = 0.2;   // [m/s]
constexpr double kStepsPerContact = 1000;

// The wall's tangential law and the rotation switch (docs/physics.md, "Model terms") do not
// change gross sliding: every law is mu |F_n| there (the viscous one, gamma_s |v_t| with the
// default gamma_s = gamma_n of the wall, is at least 0.14 gamma_n against a cap of at most
// 0.06 gamma_n), and the force does not depend on the tangential mass; without rotation the
// spin stays zero.
struct WallObliqueCase {
  const char* name;
  Wall wall;
  bool clip;
  WallFriction law = WallFriction::spring;
  bool rotation = true;
};

class WallObliqueImpact : public ::testing::TestWithParam<WallObliqueCase> {
 protected:
  void SetUp() override {
    p_ = isolated_params();
    p_.contact.mu_pw = kMu;
    p_.contact.clip_attraction = GetParam().clip;
    p_.contact.wall_friction = GetParam().law;
    p_.contact.rotation = GetParam().rotation;
    // A stiff spring (10x the default 2/7 k_n) reaches the Coulomb cap within the first step.
    // With the default the spring needs t* = mu gamma_n v_n / (k_s v_t) to catch up with the
    // dashpot's jump of F_n at contact onset, which costs 2 mu zeta^2 k_n v_n / (k_s v_t J) =
    // 1.5e-3 of the impulse (measured 1.6e-3): a true property of the spring model, not sliding.
    p_.contact.k_s_ratio = 20.0 / 7.0;
    result_ = simulate_wall_impact(p_, kLarge, GetParam().wall, kNormalSpeed, kTangentialSpeed, kStepsPerContact);
    // J from the realised e where the relation is exact (clipped), else from the closed form.
    impulse_factor_ = GetParam().clip ? 1.0 + result_.restitution
                                      : unclipped_absolute_normal_impulse(p_.contact.restitution_pw);
  }
  // Tangential axis of the request: x on the cap, z on the mantle.
  int tangential_axis() const { return GetParam().wall == Wall::cap ? 0 : 2; }

  SimulationParams p_;
  ImpactResult result_;
  double impulse_factor_ = 0;
};

// Clipped: exact while the spring is saturated at every step (measured 2e-14). Unclipped: J
// carries the O(dt) error of the normal impulse's shape (measured 2e-5 at N = 1000). 1e-3 covers
// both and is 13x tighter than the 1.3 % the textbook mu (1 + e) would miss by.
TEST_P(WallObliqueImpact, TangentialVelocityDropsByMuTimesTheAbsoluteNormalImpulse) {
  const double v_t_after = result_.velocity[0][tangential_axis()];
  const double expected = kTangentialSpeed - kMu * impulse_factor_ * kNormalSpeed;
  EXPECT_NEAR(v_t_after, expected, 1e-3 * kMu * impulse_factor_ * kNormalSpeed);
}

// The friction acts at the contact point, a lever arm r from the centre: omega' = (5/2) dv_t / r.
// On the cap (normal -z, slip +x) the spin is about -y, on the mantle (normal -x, slip +z) about +y.
TEST_P(WallObliqueImpact, SpinIsFiveHalvesMuTimesTheAbsoluteNormalImpulseOverRadius) {
  const double r = sphere_radius(p_, kLarge);
  const double sign = GetParam().wall == Wall::cap ? -1.0 : 1.0;
  const double expected = sign * 2.5 * kMu * impulse_factor_ * kNormalSpeed / r;
  if (!GetParam().rotation) {
    EXPECT_EQ(result_.omega[0], Vec3::Zero()) << "no torques: the spin stays exactly zero";
    return;
  }
  EXPECT_NEAR(result_.omega[0].y(), expected, 1e-3 * std::abs(expected));  // as for v_t' above
}

INSTANTIATE_TEST_SUITE_P(Walls, WallObliqueImpact,
                         ::testing::Values(WallObliqueCase{"CapUnclipped", Wall::cap, false},
                                           WallObliqueCase{"CapClipped", Wall::cap, true},
                                           WallObliqueCase{"MantleUnclipped", Wall::mantle, false},
                                           WallObliqueCase{"MantleClipped", Wall::mantle, true},
                                           WallObliqueCase{"CapViscous", Wall::cap, false, WallFriction::viscous},
                                           WallObliqueCase{"MantleViscous", Wall::mantle, false, WallFriction::viscous},
                                           WallObliqueCase{"CapViscousWithoutRotation", Wall::cap, false,
                                                           WallFriction::viscous, false},
                                           WallObliqueCase{"MantleSpringWithoutRotation", Wall::mantle, false,
                                                           WallFriction::spring, false}),
                         [](const auto& info) { return std::string(info.param.name); });

// Particle-particle: viscous gamma_s |v_slip| capped by mu |F_n|. gamma_s = 5 gamma_n makes the
// cap bind throughout: the viscous force exceeds mu |F_n| once gamma_s_ratio > mu v_n /
// (2 zeta v_slip,min) = 0.2. Two equal large spheres in the centre-of-mass frame, each moving with
// (v_n, v_t) toward the other: per sphere the relations above hold with its own v_n, v_t.
// Slow normal speed keeps the normal's rotation during the contact small (see below).
class PairObliqueImpact : public ::testing::TestWithParam<bool> {
 protected:
  static constexpr double kPairNormalSpeed = 0.005;  // [m/s] per sphere
  void SetUp() override {
    p_ = isolated_params();
    p_.contact.mu_pp = kMu;
    p_.contact.gamma_s_ratio = 5.0;
    p_.contact.clip_attraction = GetParam();
    result_ = simulate_oblique_pair(p_, kLarge, kPairNormalSpeed, 2.0 * kPairNormalSpeed, kStepsPerContact);
    const double e = p_.contact.restitution_pp;
    impulse_factor_ = GetParam() ? 1.0 + clipped_restitution(e) : unclipped_absolute_normal_impulse(e);
  }
  SimulationParams p_;
  ImpactResult result_;
  double impulse_factor_ = 0;
};

// Measured in the fixed frame while the line of centres turns by +-v_t t_c / (2 r) = +-3.6e-4 rad
// (centred on the mid-contact): the normal impulse leaks at most 3.6e-4 / mu = 3.6e-3 of the
// tangential one into v_t; measured 8.4e-4 (unclipped) and 9.2e-4 (clipped). Tolerance 2e-3,
// against the 4.5 % the textbook mu (1 + e) would miss by.
TEST_P(PairObliqueImpact, TangentialVelocityDropsByMuTimesTheAbsoluteNormalImpulse) {
  const double v_t = 2.0 * kPairNormalSpeed;
  const double expected = v_t - kMu * impulse_factor_ * kPairNormalSpeed;
  EXPECT_NEAR(result_.velocity[0].y(), expected, 2e-3 * kMu * impulse_factor_ * kPairNormalSpeed);
}

// The spin sees the tangential impulse in the contact frame, so the tilt drops out: only the
// O(dt) error of J remains (measured <= 1.6e-4 at N = 1000). Both spheres spin alike about -z.
TEST_P(PairObliqueImpact, SpinOfEachSphereIsFiveHalvesMuTimesTheAbsoluteNormalImpulseOverRadius) {
  const double r = sphere_radius(p_, kLarge);
  const double expected = -2.5 * kMu * impulse_factor_ * kPairNormalSpeed / r;
  EXPECT_NEAR(result_.omega[0].z(), expected, 5e-4 * std::abs(expected));
  EXPECT_NEAR(result_.omega[1].z(), expected, 5e-4 * std::abs(expected));
}

INSTANTIATE_TEST_SUITE_P(Dashpot, PairObliqueImpact, ::testing::Values(false, true),
                         [](const auto& info) { return std::string(info.param ? "Clipped" : "Unclipped"); });

}  // namespace
