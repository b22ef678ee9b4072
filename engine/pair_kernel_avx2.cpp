// The pair kernel on AVX2: four contacts per instruction. This file alone is compiled with
// -mavx2 (and no FMA); select_pair_kernel (pair_kernel_sse2.cpp) calls it only on CPUs
// that have AVX2. Everything here has internal linkage.
#include <immintrin.h>

#include "pair_kernel_impl.h"

#ifndef __AVX2__
#error "pair_kernel_avx2.cpp must be compiled with -mavx2"
#endif
#ifdef __FMA__
#error "pair_kernel_avx2.cpp must not be compiled with FMA: the lanes must round as the scalar law"
#endif

namespace segwave::detail {
namespace {

struct PackAvx2 {
  static constexpr int W = 4;
  __m256d v;
  static PackAvx2 set1(double x) { return {_mm256_set1_pd(x)}; }
  template <class F>
  static PackAvx2 make(F f) { return {_mm256_set_pd(f(3), f(2), f(1), f(0))}; }
  friend PackAvx2 operator+(PackAvx2 a, PackAvx2 b) { return {_mm256_add_pd(a.v, b.v)}; }
  friend PackAvx2 operator-(PackAvx2 a, PackAvx2 b) { return {_mm256_sub_pd(a.v, b.v)}; }
  friend PackAvx2 operator*(PackAvx2 a, PackAvx2 b) { return {_mm256_mul_pd(a.v, b.v)}; }
  friend PackAvx2 operator/(PackAvx2 a, PackAvx2 b) { return {_mm256_div_pd(a.v, b.v)}; }
  static PackAvx2 sqrt(PackAvx2 a) { return {_mm256_sqrt_pd(a.v)}; }
  static PackAvx2 lt(PackAvx2 a, PackAvx2 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_LT_OQ)}; }
  static PackAvx2 gt(PackAvx2 a, PackAvx2 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_GT_OQ)}; }
  static PackAvx2 select(PackAvx2 m, PackAvx2 a, PackAvx2 b) { return {_mm256_blendv_pd(b.v, a.v, m.v)}; }
  static PackAvx2 and_not(PackAvx2 m, PackAvx2 a) { return {_mm256_andnot_pd(m.v, a.v)}; }
  static PackAvx2 abs(PackAvx2 a) { return {_mm256_andnot_pd(_mm256_set1_pd(-0.0), a.v)}; }
  static PackAvx2 neg(PackAvx2 a) { return {_mm256_xor_pd(_mm256_set1_pd(-0.0), a.v)}; }
  // std::max(a, b): a where unordered.
  static PackAvx2 max(PackAvx2 a, PackAvx2 b) { return {_mm256_max_pd(b.v, a.v)}; }
  static unsigned movemask(PackAvx2 m) { return static_cast<unsigned>(_mm256_movemask_pd(m.v)); }
  void store(double* out) const { _mm256_storeu_pd(out, v); }
};

int64_t find_touching(const PairKernelArgs& a, int64_t b, int64_t e, int32_t* t) {
  return find_touching_impl<PackAvx2>(a, b, e, t);
}
double contacts(const PairKernelArgs& a, const int32_t* t, int64_t n, int32_t end, ForeignContacts* foreign) {
  return contacts_impl<PackAvx2>(a, t, n, end, foreign);
}

}  // namespace

const PairKernel kPairKernelAvx2 = {"avx2", find_touching, contacts};

}  // namespace segwave::detail
