// 64-bit FNV-1a: a stable, portable hash for run keys and state fingerprints (not cryptographic).
#pragma once

#include <cstddef>
#include <cstdint>

namespace segwave {

inline constexpr uint64_t kFnvOffset = 0xcbf29ce484222325ULL;

inline uint64_t fnv1a(const void* data, std::size_t n, uint64_t h = kFnvOffset) {
  const auto* b = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) {
    h ^= b[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

}  // namespace segwave
