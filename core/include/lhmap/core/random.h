// Seeded draws that give the same numbers with every compiler and standard library.
//
// The standard's distributions are implementation-defined (libstdc++ and libc++ turn one engine
// output into different numbers), so the simulator and the perturbation sampler draw through
// these two functions instead. Each computes what libstdc++ (GCC 12, Debian 12) computes for
// std::mt19937_64, so every stream drawn before they existed keeps its values; a test checks
// that against std:: wherever the build uses libstdc++ (tests/core/random_test.cc).
//
// Draw one number per statement: the order in which the arguments of one call are evaluated is
// left to the compiler (g++ goes right to left, clang left to right).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace lhmap {

/// Uniform in [a, b): one engine output scaled to [0, 1) as libstdc++'s generate_canonical does
/// (rounded to double, divided by 2^64, kept below 1), then `u * (b - a) + a`.
inline double UniformReal(std::mt19937_64& rng, double a, double b) {
  constexpr double kTwoTo64 = 18446744073709551616.0;
  double u = static_cast<double>(rng()) / kTwoTo64;
  if (u >= 1.0) u = std::nextafter(1.0, 0.0);
  return u * (b - a) + a;
}

/// The 128-bit product a * b as its high and low 64 bits, in portable C++.
inline void Multiply128(uint64_t a, uint64_t b, uint64_t* high, uint64_t* low) {
  constexpr uint64_t kLow32 = 0xffffffffu;
  const uint64_t p0 = (a & kLow32) * (b & kLow32), p1 = (a & kLow32) * (b >> 32);
  const uint64_t p2 = (a >> 32) * (b & kLow32), p3 = (a >> 32) * (b >> 32);
  const uint64_t middle = (p0 >> 32) + (p1 & kLow32) + (p2 & kLow32);
  *low = (p0 & kLow32) | (middle << 32);
  *high = p3 + (p1 >> 32) + (p2 >> 32) + (middle >> 32);
}

/// Uniform integer in [0, n) for n >= 1: Lemire's multiply-and-reject, as libstdc++'s
/// uniform_int_distribution does for a 64-bit engine.
inline uint64_t UniformIndex(std::mt19937_64& rng, uint64_t n) {
  uint64_t high = 0, low = 0;
  Multiply128(rng(), n, &high, &low);
  if (low < n) {
    const uint64_t threshold = (0 - n) % n;
    while (low < threshold) Multiply128(rng(), n, &high, &low);
  }
  return high;
}

}  // namespace lhmap
