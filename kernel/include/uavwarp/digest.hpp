// 64-bit digests: the fingerprint's building block. Fast, deterministic, platform-independent
// for a given byte order.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>

namespace uavwarp {

inline constexpr std::uint64_t mix64(std::uint64_t x) noexcept {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}

// A streaming digest. Order-sensitive: feeding a then b differs from b then a.
class Digest {
 public:
  constexpr Digest() = default;
  constexpr explicit Digest(std::uint64_t seed) : h_(mix64(seed ^ kInit)) {}

  constexpr Digest& add(std::uint64_t v) noexcept {
    h_ = mix64(h_ ^ (v + kStep + (h_ << 6) + (h_ >> 2)));
    return *this;
  }
  Digest& add(double v) noexcept { return add(std::bit_cast<std::uint64_t>(v)); }
  Digest& add_bytes(std::span<const std::byte> bytes) noexcept {
    std::size_t i = 0;
    for (; i + 8 <= bytes.size(); i += 8) {
      std::uint64_t w;
      std::memcpy(&w, bytes.data() + i, 8);
      add(w);
    }
    if (i < bytes.size()) {
      std::uint64_t w = 0;
      std::memcpy(&w, bytes.data() + i, bytes.size() - i);
      add(w ^ (static_cast<std::uint64_t>(bytes.size() - i) << 56));
    }
    return add(static_cast<std::uint64_t>(bytes.size()));
  }
  constexpr std::uint64_t value() const noexcept { return h_; }
  // The value is the whole state: a digest saved as value() (a checkpoint) goes on from there.
  static constexpr Digest resume(std::uint64_t value) noexcept {
    Digest d;
    d.h_ = value;
    return d;
  }

 private:
  static constexpr std::uint64_t kInit = 0x243f6a8885a308d3ULL;
  static constexpr std::uint64_t kStep = 0x9e3779b97f4a7c15ULL;
  std::uint64_t h_ = kInit;
};

std::string to_hex(std::uint64_t v);

}  // namespace uavwarp
