#pragma once
// Cache-line / SIMD aligned storage for the structure-of-arrays batch buffers.
#include <cstddef>
#include <new>
#include <vector>

namespace hybridlearn {

inline constexpr std::size_t kAlignment = 64;  // one cache line, one AVX-512 register

template <class T>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() noexcept = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{kAlignment}));
  }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, std::align_val_t{kAlignment}); }
  template <class U>
  bool operator==(const AlignedAllocator<U>&) const noexcept { return true; }
};

template <class T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

// Lanes are padded to a multiple of this so every SoA row starts aligned.
inline constexpr int kLanePad = 8;
inline constexpr int padded_lanes(int lanes) { return (lanes + kLanePad - 1) / kLanePad * kLanePad; }

}  // namespace hybridlearn
