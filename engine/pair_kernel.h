// The particle-particle contact kernel of the pair pass (internal to the engine).
//
// Two steps over one thread's block of half-list slots:
//   1. find_touching: the distance test of every slot, flat over the block (not row by row, so
//      that short rows cost no mispredicted loop exits); compacts the touching slots, in slot
//      order, into `touching`.
//   2. contacts: the contact forces of the touching slots, W at a time in the lanes of a SIMD
//      register, whatever rows they belong to. Adds the force and n x F_t to both particles'
//      sums (the partner's with the force reversed), contact after contact in the order given;
//      for a partner that another thread owns, hands the values over instead.
//
// Every lane performs exactly the IEEE operations of the scalar contact law (contact_law.h,
// docs/physics.md), in the same order, with no fused multiply-add: the results are the same
// bits for every kernel (SSE2, AVX2) and every thread count. The kernel is chosen once per
// Simulation from the CPU; SEGWAVE_SIMD=sse2|avx2 forces one (tests compare them bit for bit).
#pragma once

#include <cstdint>

#include "contact_law.h"

namespace segwave::detail {

struct PairKernelArgs {
  const double* x;          // positions, 3 per particle
  const double* v;          // velocities
  const double* w;          // angular velocities
  const double* radius;     // per particle
  // Where partners' positions and velocities are read: x, v, w, or the shadow copies that
  // the partners' threads publish (BlockScheduler::publish_shadow, block_scheduler.h).
  const double* xj;
  const double* vj;
  const double* wj;
  const int32_t* row_of;    // per slot: the row particle i
  const int32_t* partner;   // per slot: the partner j > i
  const uint8_t* kind;      // per slot: pair kind (species a + b)
  double* force;            // per particle, 3: sum of contact forces (zeroed by the caller)
  double* cross;            // per particle, 3: sum of n x F_t
  double contact_distance_sq[3];  // (r_a + r_b)^2 per pair kind
  double contact_distance[3];     // r_a + r_b
  double inv_min_radius[3];       // 1 / min(r_a, r_b)
  PairLaw law;                    // the contact law and its coefficients per pair kind
};

struct ForeignContacts {
  int32_t* slot;
  double* value;  // 6 per slot
  int64_t count;
};

struct PairKernel {
  const char* name;
  // Distance test of slots [slot_begin, slot_end); returns the number of touching slots
  // written to `touching` (room for slot_end - slot_begin entries).
  int64_t (*find_touching)(const PairKernelArgs& a, int64_t slot_begin, int64_t slot_end, int32_t* touching);
  // Contacts of touching[0 .. n), in that order; returns max overlap / smaller radius over
  // them (0 if none). Each contact is added to force/cross of its row particle and, with the
  // force reversed, of its partner; a partner >= partner_end belongs to another thread, and
  // the contact's slot and values (force on the row particle, n x F_t) are appended to
  // `foreign` instead (room for n entries), for that thread to add.
  double (*contacts)(const PairKernelArgs& a, const int32_t* touching, int64_t n, int32_t partner_end,
                     ForeignContacts* foreign);
};

extern const PairKernel kPairKernelSse2;
extern const PairKernel kPairKernelAvx2;

// The kernel for a new Simulation: AVX2 where the CPU has it, else SSE2, unless SEGWAVE_SIMD says
// otherwise (throws std::invalid_argument on an unknown value or an unsupported request).
const PairKernel& select_pair_kernel();

}  // namespace segwave::detail
