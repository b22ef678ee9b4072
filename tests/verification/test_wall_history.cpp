// The wall spring's history is kept in the tangent plane of the contact as the contact normal
// turns (a sphere rolling and sliding around the rotating mantle), at its length.
#include <gtest/gtest.h>

#include <cmath>

#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

TEST(WallSpring, HistoryStaysInTheTangentPlaneAsTheContactNormalTurns) {
  SimulationParams p = isolated_params();
  p.drum.gravity = 9.81;
  p.drum.omega = 6.0;  // fast enough that the sphere is dragged up the mantle and slips back
  const double r = sphere_radius(p, kLarge);
  // Resting on the mantle bottom, with a spin that makes it slide along the circumference.
  Simulation sim(make_state(p, {{kLarge, Vec3(0.0, -(p.drum.radius - r) + 1e-6, 0.0), Vec3::Zero(),
                                 Vec3(0.0, 0.0, 40.0)}}));
  double turned = 0.0;
  Vec3 n_first = Vec3::Zero();
  int checked = 0;
  for (int k = 0; k < 40000; ++k) {
    sim.step();
    const SimulationState& s = sim.state();
    const Vec3& x = s.position[0];
    const Vec3& h = s.wall_spring[kMantle][0];
    if (h.squaredNorm() == 0.0) continue;
    const Vec3 n = Vec3(-x.x(), -x.y(), 0.0).normalized();
    if (checked++ == 0) n_first = n;
    turned = std::max(turned, std::acos(std::clamp(n.dot(n_first), -1.0, 1.0)));
    // After each update the history is exactly orthogonal to the normal of that update (the
    // current positions): only round-off of the projection remains, ~1e-16 relative.
    ASSERT_LE(std::abs(h.dot(n)), 1e-12 * h.norm()) << "step " << s.step;
  }
  EXPECT_GT(checked, 1000);
  // The contact point moved around the mantle far enough that an unprojected history would
  // have tilted by this angle out of the tangent plane.
  EXPECT_GT(turned, 0.05) << "the normal must turn for this test to mean anything";
}
