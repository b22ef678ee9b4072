// The pair kernel's body, written once over a SIMD pack type P (internal: included only by
// pair_kernel_sse2.cpp and pair_kernel_avx2.cpp, each with its own P in an anonymous
// namespace, so that no code compiled for AVX2 can be linked into the SSE2 path).
//
// P provides: W (lanes), set1, make(f) (lane l = f(l)), + - * /, sqrt, lt, gt (all-ones
// masks), select(mask, a, b), and_not(mask, a) (a where mask is clear, else +0), abs, neg,
// max, movemask, store. Each is one IEEE operation (or a pure bit selection) per lane.
#pragma once

#include <cstdint>

#include "pair_kernel.h"

namespace segwave::detail {
namespace {

template <class P>
int64_t find_touching_impl(const PairKernelArgs& a, int64_t slot_begin, int64_t slot_end, int32_t* touching) {
  constexpr int W = P::W;
  const double* X = a.x;
  const double* XJ = a.xj;
  int64_t n = 0;
  int64_t slot = slot_begin;
  for (; slot + W <= slot_end; slot += W) {
    int i[W], j[W];
    for (int l = 0; l < W; ++l) {
      i[l] = a.row_of[slot + l];
      j[l] = a.partner[slot + l];
    }
    const P d0 = P::make([&](int l) { return X[3 * i[l]]; }) - P::make([&](int l) { return XJ[3 * j[l]]; });
    const P d1 = P::make([&](int l) { return X[3 * i[l] + 1]; }) - P::make([&](int l) { return XJ[3 * j[l] + 1]; });
    const P d2 = P::make([&](int l) { return X[3 * i[l] + 2]; }) - P::make([&](int l) { return XJ[3 * j[l] + 2]; });
    const P dist_sq = (d0 * d0 + d1 * d1) + d2 * d2;
    const P cut_sq = P::make([&](int l) { return a.contact_distance_sq[a.kind[slot + l]]; });
    const unsigned hits = P::movemask(P::lt(dist_sq, cut_sq));
    for (int l = 0; l < W; ++l) {
      touching[n] = static_cast<int32_t>(slot + l);
      n += (hits >> l) & 1u;
    }
  }
  for (; slot < slot_end; ++slot) {
    const int i = a.row_of[slot], j = a.partner[slot];
    const double d0 = X[3 * i] - XJ[3 * j], d1 = X[3 * i + 1] - XJ[3 * j + 1], d2 = X[3 * i + 2] - XJ[3 * j + 2];
    const double dist_sq = (d0 * d0 + d1 * d1) + d2 * d2;
    touching[n] = static_cast<int32_t>(slot);
    n += dist_sq < a.contact_distance_sq[a.kind[slot]];
  }
  return n;
}

// The contacts of W touching slots: their geometry and relative velocity here, their force from
// the pair law (contact_law.h, PairLaw::force on the pack's lanes); lanes past the end repeat
// the last contact (the same values again) and are neither stored nor summed.
template <class P>
double contacts_impl(const PairKernelArgs& a, const int32_t* touching, int64_t n, int32_t partner_end,
                     ForeignContacts* foreign) {
  constexpr int W = P::W;
  const double* X = a.x;
  const double* V = a.v;
  const double* Wv = a.w;
  const double* XJ = a.xj;
  const double* VJ = a.vj;
  const double* WJ = a.wj;
  const P one = P::set1(1.0);
  P max_ratio = P::set1(0.0);
  for (int64_t k = 0; k < n; k += W) {
    int slot[W], i[W], j[W], kind[W];
    for (int l = 0; l < W; ++l) {
      slot[l] = touching[k + l < n ? k + l : n - 1];
      i[l] = a.row_of[slot[l]];
      j[l] = a.partner[slot[l]];
      kind[l] = a.kind[slot[l]];
    }
    const auto at = [&](const double* base, const int* idx, int c) {
      return P::make([&](int l) { return base[3 * idx[l] + c]; });
    };
    const P d0 = at(X, i, 0) - at(XJ, j, 0);
    const P d1 = at(X, i, 1) - at(XJ, j, 1);
    const P d2 = at(X, i, 2) - at(XJ, j, 2);
    const P dist_sq = (d0 * d0 + d1 * d1) + d2 * d2;
    const P r_sum = P::make([&](int l) { return a.contact_distance[kind[l]]; });
    const P ri = P::make([&](int l) { return a.radius[i[l]]; });
    const P rj = P::make([&](int l) { return a.radius[j[l]]; });
    const P dist = P::sqrt(dist_sq);
    const P inv_dist = one / dist;
    const P n0 = d0 * inv_dist, n1 = d1 * inv_dist, n2 = d2 * inv_dist;  // from j to i
    const P overlap = r_sum - dist;
    // Relative velocity of i with respect to j at the contact point:
    // u = v_i - v_j - (r_i w_i + r_j w_j) x n.
    const P a0 = ri * at(Wv, i, 0) + rj * at(WJ, j, 0);
    const P a1 = ri * at(Wv, i, 1) + rj * at(WJ, j, 1);
    const P a2 = ri * at(Wv, i, 2) + rj * at(WJ, j, 2);
    const P u0 = (at(V, i, 0) - at(VJ, j, 0)) - (a1 * n2 - a2 * n1);
    const P u1 = (at(V, i, 1) - at(VJ, j, 1)) - (a2 * n0 - a0 * n2);
    const P u2 = (at(V, i, 2) - at(VJ, j, 2)) - (a0 * n1 - a1 * n0);
    const P vn = (u0 * n0 + u1 * n1) + u2 * n2;
    const auto per_kind = [&](const double* table) { return P::make([&](int l) { return table[kind[l]]; }); };
    const P u[3] = {u0, u1, u2}, nrm[3] = {n0, n1, n2};
    P f_n, f_t[3];
    a.law.force<P>(per_kind, overlap, u, vn, nrm, f_n, f_t);
    const P ft0 = f_t[0], ft1 = f_t[1], ft2 = f_t[2];
    const P f0 = f_n * n0 + ft0, f1 = f_n * n1 + ft1, f2 = f_n * n2 + ft2;
    const P c0 = n1 * ft2 - n2 * ft1, c1 = n2 * ft0 - n0 * ft2, c2 = n0 * ft1 - n1 * ft0;  // n x F_t
    max_ratio = P::max(max_ratio, overlap * P::make([&](int l) { return a.inv_min_radius[kind[l]]; }));
    double F[6][W];
    f0.store(F[0]);
    f1.store(F[1]);
    f2.store(F[2]);
    c0.store(F[3]);
    c1.store(F[4]);
    c2.store(F[5]);
    const int valid = n - k < W ? static_cast<int>(n - k) : W;
    // Contact after contact in the given order: each particle's sums take its contacts in it.
    for (int l = 0; l < valid; ++l) {
      double* fi = a.force + 3 * i[l];
      double* ci = a.cross + 3 * i[l];
      for (int c = 0; c < 3; ++c) {
        fi[c] += F[c][l];
        ci[c] += F[3 + c][l];
      }
      if (j[l] >= partner_end) {  // another thread's particle: handed over
        foreign->slot[foreign->count] = slot[l];
        for (int c = 0; c < 6; ++c) foreign->value[6 * foreign->count + c] = F[c][l];
        ++foreign->count;
        continue;
      }
      double* fj = a.force + 3 * j[l];
      double* cj = a.cross + 3 * j[l];
      for (int c = 0; c < 3; ++c) {
        fj[c] -= F[c][l];      // Newton's third law
        cj[c] += F[3 + c][l];  // n x F_t is the same seen from j (both factors change sign)
      }
    }
  }
  double lanes[W];
  max_ratio.store(lanes);
  double m = 0.0;
  for (int l = 0; l < W; ++l) m = lanes[l] > m ? lanes[l] : m;
  return m;
}

}  // namespace
}  // namespace segwave::detail
