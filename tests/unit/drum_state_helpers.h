// Hand-built drum states for the observable tests: the paper drum's sizes and one particle at a
// time. Shared by test_observables.cpp and test_measures.cpp.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

#include "params.h"
#include "rng.h"
#include "state.h"

namespace segwave::drum_test {

constexpr double kR = 0.035;    // paper drum radius [m]
constexpr double kL = 0.070;    // paper drum length [m]
constexpr double kRs = 0.001;   // small radius [m]
constexpr double kRl = 0.0015;  // large radius [m]
constexpr double kPi = std::numbers::pi;

// Appends one particle at rest; ids in order of addition.
inline void add(SimulationState& s, int species, double radius, const Vec3& x) {
  s.id.push_back(static_cast<int32_t>(s.id.size()));
  s.species.push_back(static_cast<uint8_t>(species));
  s.radius.push_back(radius);
  s.position.push_back(x);
  s.velocity.push_back(Vec3::Zero());
  s.omega.push_back(Vec3::Zero());
}

// A point at distance r_perp from the axis, at polar angle phi in the x-y plane.
inline Vec3 at(double r_perp, double phi, double z) { return {r_perp * std::cos(phi), r_perp * std::sin(phi), z}; }

// Bed of both species filling the drum below the plane y = tan(angle) x + offset (every sphere
// wholly below it and inside the drum), at about a packing's number density; a random gas, not
// a packing: the observable only sees positions.
inline SimulationState tilted_bed(double angle_deg, double offset, uint64_t seed) {
  const double slope = std::tan(angle_deg * kPi / 180.0);
  Rng rng(seed);
  SimulationState s;
  const int n_target = 12000;  // ~0.6 solid fraction of half the drum for a 50/50 volume mixture
  while (static_cast<int>(s.size()) < n_target) {
    const int species = rng.uniform() < 0.77 ? kSmall : kLarge;  // equal volumes: 3.375 : 1 in number
    const double r = species == kSmall ? kRs : kRl;
    const Vec3 x(kR * (2 * rng.uniform() - 1), kR * (2 * rng.uniform() - 1), 0.5 * kL * (2 * rng.uniform() - 1));
    if (std::hypot(x.x(), x.y()) > kR - r || std::abs(x.z()) > 0.5 * kL - r) continue;
    if (x.y() + r > slope * x.x() + offset) continue;
    add(s, species, r, x);
  }
  return s;
}

}  // namespace segwave::drum_test
