#include <gtest/gtest.h>

#include "contact_law.h"

using namespace segwave;

// Closed form of PHYSICS.md: gamma_n and t_c reproduce e = exp(-gamma_n t_c / (2 m_eff)).
TEST(ContactLaw, ClosedFormsAreConsistent) {
  const double k = 8000.0, m = 1e-5, e = 0.58;
  const double gamma = normal_damping(k, m, e);
  const double tc = contact_time(k, m, e);
  EXPECT_NEAR(std::exp(-gamma * tc / (2.0 * m)), e, 1e-12);  // algebraic identity: round-off only
}
