// The pair kernel on SSE2 (every x86-64 CPU): two contacts per instruction. Also the kernel
// selection (pair_kernel.h).
#include <emmintrin.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

#include "pair_kernel_impl.h"

namespace segwave::detail {
namespace {

struct PackSse2 {
  static constexpr int W = 2;
  __m128d v;
  static PackSse2 set1(double x) { return {_mm_set1_pd(x)}; }
  template <class F>
  static PackSse2 make(F f) { return {_mm_set_pd(f(1), f(0))}; }
  friend PackSse2 operator+(PackSse2 a, PackSse2 b) { return {_mm_add_pd(a.v, b.v)}; }
  friend PackSse2 operator-(PackSse2 a, PackSse2 b) { return {_mm_sub_pd(a.v, b.v)}; }
  friend PackSse2 operator*(PackSse2 a, PackSse2 b) { return {_mm_mul_pd(a.v, b.v)}; }
  friend PackSse2 operator/(PackSse2 a, PackSse2 b) { return {_mm_div_pd(a.v, b.v)}; }
  static PackSse2 sqrt(PackSse2 a) { return {_mm_sqrt_pd(a.v)}; }
  static PackSse2 lt(PackSse2 a, PackSse2 b) { return {_mm_cmplt_pd(a.v, b.v)}; }
  static PackSse2 gt(PackSse2 a, PackSse2 b) { return {_mm_cmpgt_pd(a.v, b.v)}; }
  static PackSse2 select(PackSse2 m, PackSse2 a, PackSse2 b) {
    return {_mm_or_pd(_mm_and_pd(m.v, a.v), _mm_andnot_pd(m.v, b.v))};
  }
  static PackSse2 and_not(PackSse2 m, PackSse2 a) { return {_mm_andnot_pd(m.v, a.v)}; }
  static PackSse2 abs(PackSse2 a) { return {_mm_andnot_pd(_mm_set1_pd(-0.0), a.v)}; }
  static PackSse2 neg(PackSse2 a) { return {_mm_xor_pd(_mm_set1_pd(-0.0), a.v)}; }
  // std::max(a, b): a where unordered.
  static PackSse2 max(PackSse2 a, PackSse2 b) { return {_mm_max_pd(b.v, a.v)}; }
  static unsigned movemask(PackSse2 m) { return static_cast<unsigned>(_mm_movemask_pd(m.v)); }
  void store(double* out) const { _mm_storeu_pd(out, v); }
};

int64_t find_touching(const PairKernelArgs& a, int64_t b, int64_t e, int32_t* t) {
  return find_touching_impl<PackSse2>(a, b, e, t);
}
double contacts(const PairKernelArgs& a, const int32_t* t, int64_t n, int32_t end, ForeignContacts* foreign) {
  return contacts_impl<PackSse2>(a, t, n, end, foreign);
}

}  // namespace

const PairKernel kPairKernelSse2 = {"sse2", find_touching, contacts};

const PairKernel& select_pair_kernel() {
  // Read on every call (each Simulation's construction), so tests can switch kernels.
  const PairKernel* chosen = [] {
    const bool has_avx2 = __builtin_cpu_supports("avx2");
    const char* env = std::getenv("SEGWAVE_SIMD");
    const std::string want = env ? env : "";
    if (want.empty() || want == "auto") return has_avx2 ? &kPairKernelAvx2 : &kPairKernelSse2;
    if (want == "sse2") return &kPairKernelSse2;
    if (want == "avx2") {
      if (!has_avx2) throw std::invalid_argument("SEGWAVE_SIMD = avx2: this CPU has no AVX2 (allowed here: auto, sse2)");
      return &kPairKernelAvx2;
    }
    throw std::invalid_argument("SEGWAVE_SIMD = " + want + ": allowed values are auto, sse2, avx2");
  }();
  return *chosen;
}

}  // namespace segwave::detail
