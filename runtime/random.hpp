#pragma once
/// @file random.hpp
/// @brief Counter-based random numbers: a value is a pure function of (seed, purpose, index), so results
/// never depend on the thread count or on the order of the calls (ecosystem.md §8).
#include <cstdint>

namespace grainlab {

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective mixing of 64 bits.
inline std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

/// Random 64 bits for stream `purpose` of `seed`, draw number `index`.
inline std::uint64_t counter_random(std::uint64_t seed, std::uint64_t purpose, std::uint64_t index) {
  return mix64(mix64(mix64(seed) ^ purpose) ^ index);
}

/// Uniform double in [0, 1) from the same counter (53 random bits).
inline double counter_uniform(std::uint64_t seed, std::uint64_t purpose, std::uint64_t index) {
  return static_cast<double>(counter_random(seed, purpose, index) >> 11) * 0x1.0p-53;
}

}  // namespace grainlab
