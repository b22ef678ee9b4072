// The contact laws of engine/contact_law.h are written once over a lane type: the pair kernels'
// SIMD lanes (SSE2, AVX2) must give exactly the bits of the law evaluated on doubles (what the
// walls and the divider run), contact by contact, in every regime of the law: sticking and
// sliding, repulsive and (clipped or not) attractive, with and without friction.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "contact_law.h"
#include "pair_kernel.h"

using namespace segwave;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

struct Contacts {
  std::vector<double> x, v, w, radius;
  std::vector<int32_t> row_of, partner;
  std::vector<uint8_t> kind;
  int pairs = 0;
};

// `pairs` disjoint touching pairs (particle 2k with 2k + 1), species, overlaps from a thousandth
// to a tenth of the contact distance, relative speeds up to 2 m/s and spins up to 200 rad/s.
Contacts make_contacts(int pairs, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), u01(0.0, 1.0);
  Contacts c;
  c.pairs = pairs;
  const double r_of[2] = {0.001, 0.0015};
  for (int k = 0; k < pairs; ++k) {
    const int si = static_cast<int>(rng() % 2), sj = static_cast<int>(rng() % 2);
    const double ri = r_of[si], rj = r_of[sj];
    double dir[3] = {unit(rng), unit(rng), unit(rng)};
    const double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    // Overlap fraction spread over four decades: deep contacts stick, shallow ones slide.
    const double overlap = (ri + rj) * std::pow(10.0, -1.0 - 3.0 * u01(rng));
    const double dist = ri + rj - overlap;
    const double xi[3] = {0.01 * unit(rng), 0.01 * unit(rng), 0.01 * unit(rng)};
    for (int q = 0; q < 3; ++q) c.x.push_back(xi[q]);
    for (int q = 0; q < 3; ++q) c.x.push_back(xi[q] - dist * dir[q] / len);
    for (int q = 0; q < 6; ++q) c.v.push_back(unit(rng));
    for (int q = 0; q < 6; ++q) c.w.push_back(100.0 * unit(rng));
    c.radius.push_back(ri);
    c.radius.push_back(rj);
    c.row_of.push_back(2 * k);
    c.partner.push_back(2 * k + 1);
    c.kind.push_back(static_cast<uint8_t>(si + sj));
  }
  return c;
}

PairLaw make_law(bool clip, double mu) {
  PairLaw law;
  law.k_n = 8000.0;
  law.mu = mu;
  law.clip = clip;
  for (int k = 0; k < 3; ++k) {
    law.gamma_n[k] = 0.05 + 0.01 * k;  // each kind its own value, so that a mixed-up kind shows
    law.gamma_s[k] = 0.03 + 0.007 * k;
  }
  return law;
}

struct Regimes {
  int sliding = 0, sticking = 0, attractive = 0;
};

// The kernel's geometry (pair_kernel_impl.h) on doubles, then the law on doubles: the force on
// the row particle, n x F_t, and the ratio overlap / smaller radius.
void scalar_contact(const Contacts& c, const PairLaw& law, int k, double f[3], double cross[3], double& ratio,
                    Regimes& seen) {
  const int i = c.row_of[k], j = c.partner[k];
  const double* xi = &c.x[3 * i];
  const double* xj = &c.x[3 * j];
  const double d[3] = {xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]};
  const double dist = std::sqrt((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2]);
  const double r_sum = c.radius[i] + c.radius[j];
  const double inv = 1.0 / dist;
  const double n[3] = {d[0] * inv, d[1] * inv, d[2] * inv};
  const double overlap = r_sum - dist;
  const double ri = c.radius[i], rj = c.radius[j];
  double a[3], u[3];
  for (int q = 0; q < 3; ++q) a[q] = ri * c.w[3 * i + q] + rj * c.w[3 * j + q];
  u[0] = (c.v[3 * i] - c.v[3 * j]) - (a[1] * n[2] - a[2] * n[1]);
  u[1] = (c.v[3 * i + 1] - c.v[3 * j + 1]) - (a[2] * n[0] - a[0] * n[2]);
  u[2] = (c.v[3 * i + 2] - c.v[3 * j + 2]) - (a[0] * n[1] - a[1] * n[0]);
  const double vn = (u[0] * n[0] + u[1] * n[1]) + u[2] * n[2];
  const int kind = c.kind[k];
  double f_n, f_t[3];
  law.force<double>([&](const double* table) { return table[kind]; }, overlap, u, vn, n, f_n, f_t);
  for (int q = 0; q < 3; ++q) f[q] = f_n * n[q] + f_t[q];
  cross[0] = n[1] * f_t[2] - n[2] * f_t[1];
  cross[1] = n[2] * f_t[0] - n[0] * f_t[2];
  cross[2] = n[0] * f_t[1] - n[1] * f_t[0];
  ratio = overlap * (1.0 / std::min(ri, rj));  // as the kernel: times the kind's inverse smaller radius
  // Which regime the contact is in (computed apart from the law, to show each one is met).
  const double raw_n = law.k_n * overlap - law.gamma_n[kind] * vn;
  double t_sq = 0.0;
  for (int q = 0; q < 3; ++q) t_sq += std::pow(law.gamma_s[kind] * (u[q] - vn * n[q]), 2);
  if (raw_n < 0.0) ++seen.attractive;
  if (law.mu > 0.0) (t_sq > std::pow(law.mu * raw_n, 2) ? seen.sliding : seen.sticking)++;
}

std::vector<const detail::PairKernel*> kernels_here() {
  std::vector<const detail::PairKernel*> k = {&detail::kPairKernelSse2};
  if (__builtin_cpu_supports("avx2")) k.push_back(&detail::kPairKernelAvx2);
  return k;
}

}  // namespace

// 37 contacts (full packs and a partial one for both widths), for each law setting: every
// kernel's forces, torque sums and largest overlap ratio equal the scalar law's bit for bit.
TEST(ContactLaw, PairKernelLanesGiveTheScalarLawsBitsInEveryRegime) {
  const Contacts c = make_contacts(37, 20261222);
  const int n = 2 * c.pairs;
  Regimes seen;
  for (const bool clip : {false, true}) {
    for (const double mu : {0.0, 0.5}) {
      const PairLaw law = make_law(clip, mu);
      std::vector<double> want_f(3 * n, 0.0), want_c(3 * n, 0.0);
      double want_ratio = 0.0;
      for (int k = 0; k < c.pairs; ++k) {
        double f[3], cr[3], ratio;
        scalar_contact(c, law, k, f, cr, ratio, seen);
        const int i = c.row_of[k], j = c.partner[k];
        for (int q = 0; q < 3; ++q) {  // the kernel's sums, from zero: += for i, -= for j, n x F_t for both
          want_f[3 * i + q] += f[q];
          want_c[3 * i + q] += cr[q];
          want_f[3 * j + q] -= f[q];
          want_c[3 * j + q] += cr[q];
        }
        want_ratio = std::max(want_ratio, ratio);
      }
      for (const detail::PairKernel* kernel : kernels_here()) {
        SCOPED_TRACE(std::string(kernel->name) + (clip ? " clipped" : " unclipped") + " mu " + std::to_string(mu));
        std::vector<double> force(3 * n, 0.0), cross(3 * n, 0.0);
        detail::PairKernelArgs args;
        args.x = args.xj = c.x.data();
        args.v = args.vj = c.v.data();
        args.w = args.wj = c.w.data();
        args.radius = c.radius.data();
        args.row_of = c.row_of.data();
        args.partner = c.partner.data();
        args.kind = c.kind.data();
        args.force = force.data();
        args.cross = cross.data();
        const double r_of[2] = {0.001, 0.0015};
        for (int a = 0; a < 2; ++a)
          for (int b = a; b < 2; ++b) {
            args.contact_distance[a + b] = r_of[a] + r_of[b];
            args.contact_distance_sq[a + b] = args.contact_distance[a + b] * args.contact_distance[a + b];
            args.inv_min_radius[a + b] = 1.0 / std::min(r_of[a], r_of[b]);
          }
        args.law = law;
        std::vector<int32_t> touching(c.pairs);
        ASSERT_EQ(kernel->find_touching(args, 0, c.pairs, touching.data()), c.pairs);
        std::vector<int32_t> foreign_slot(c.pairs);
        std::vector<double> foreign_value(6 * c.pairs);
        detail::ForeignContacts foreign{foreign_slot.data(), foreign_value.data(), 0};
        const double ratio = kernel->contacts(args, touching.data(), c.pairs, n, &foreign);
        EXPECT_EQ(foreign.count, 0);
        EXPECT_TRUE(same_bits(ratio, want_ratio)) << ratio << " vs " << want_ratio;
        for (int q = 0; q < 3 * n; ++q) {
          EXPECT_TRUE(same_bits(force[q], want_f[q])) << "force[" << q << "] " << force[q] << " vs " << want_f[q];
          EXPECT_TRUE(same_bits(cross[q], want_c[q])) << "cross[" << q << "] " << cross[q] << " vs " << want_c[q];
        }
      }
    }
  }
  // Every regime was met (else the comparison above would not cover it).
  EXPECT_GT(seen.sliding, 10);
  EXPECT_GT(seen.sticking, 10);
  EXPECT_GT(seen.attractive, 4);
}

// The normal law on doubles: seed eq. (1), and the clip gives +0 (not -0) where it acts.
TEST(ContactLaw, LinearSpringDashpotIsSeedEquationOneAndClipsToPositiveZero) {
  EXPECT_EQ(LinearSpringDashpot::normal_force(8000.0, 0.5, 1e-5, -0.2, false), 8000.0 * 1e-5 - 0.5 * -0.2);
  const double pulled = LinearSpringDashpot::normal_force(8000.0, 0.5, 1e-6, 1.0, false);
  EXPECT_LT(pulled, 0.0);
  const double clipped = LinearSpringDashpot::normal_force(8000.0, 0.5, 1e-6, 1.0, true);
  EXPECT_TRUE(same_bits(clipped, 0.0));
  EXPECT_EQ(LinearSpringDashpot::normal_force(8000.0, 0.5, 1e-5, -0.2, true), 8000.0 * 1e-5 - 0.5 * -0.2);
}

// The tangential laws on doubles: below the cap the viscous force is -gamma_s u_t exactly; above
// it, |F_t| = mu |F_n| along -u_t. The spring is truncated at the cap (h = -F_t / k_s).
TEST(ContactLaw, TangentialLawsStickBelowAndSlideOnTheCoulombCap) {
  const double n[3] = {0.0, 0.0, 1.0};
  const double u[3] = {0.3, -0.4, 7.0};  // slip (0.3, -0.4, 0): 0.5 m/s
  double f_t[3];
  ViscousCoulomb::force(0.1, 0.5, 1.0, u, 7.0, n, f_t);  // |gamma u_t| = 0.05 < 0.5
  EXPECT_EQ(f_t[0], -(0.1 * 0.3));
  EXPECT_EQ(f_t[1], -(0.1 * -0.4));
  EXPECT_EQ(f_t[2], -(0.1 * 0.0));
  ViscousCoulomb::force(0.1, 0.5, 0.02, u, 7.0, n, f_t);  // cap 0.01
  EXPECT_NEAR(std::hypot(f_t[0], f_t[1]), 0.01, 1e-17);
  EXPECT_NEAR(f_t[0] / f_t[1], 0.3 / -0.4, 1e-15);
  EXPECT_LT(f_t[0], 0.0);
  double hist[3] = {0.0, 0.0, 0.0};
  const double slip[3] = {0.3, -0.4, 0.0};
  SpringCoulomb::force(100.0, 0.5, 1.0, slip, n, 1e-3, hist, f_t);  // |k h| = 0.05 < 0.5
  EXPECT_EQ(hist[0], 1e-3 * 0.3);
  EXPECT_EQ(f_t[0], -100.0 * (1e-3 * 0.3));
  SpringCoulomb::force(1e5, 0.5, 0.02, slip, n, 1e-3, hist, f_t);  // cap 0.01: truncated
  EXPECT_NEAR(std::hypot(f_t[0], f_t[1]), 0.01, 1e-15);
  EXPECT_NEAR(hist[0], -f_t[0] / 1e5, 1e-20);
  EXPECT_NEAR(hist[1], -f_t[1] / 1e5, 1e-20);
}
