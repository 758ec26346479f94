#include "hotfire/sim/random.h"

#include <cmath>

namespace hotfire::sim {
namespace {

constexpr uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

uint64_t SplitMix64::Next() {
  uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

Random::Random(uint64_t seed) {
  SplitMix64 seeder(seed);
  for (uint64_t& word : s_) word = seeder.Next();
}

Random Random::FromState(const std::array<uint64_t, 4>& state) {
  if (state == std::array<uint64_t, 4>{}) return Random(0);
  Random r;
  r.s_ = state;
  return r;
}

Random Random::ForStream(uint64_t seed, uint64_t stream) {
  return Random(SplitMix64(seed).Next() ^ SplitMix64(~stream).Next());
}

uint64_t Random::NextU64() {
  const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = Rotl(s_[3], 45);
  return result;
}

double Random::Uniform() {
  return static_cast<double>(NextU64() >> 11) * 0x1.0p-53;
}

double Random::Normal() {
  if (has_cached_normal_) {
    has_cached_normal_ = false;
    return cached_normal_;
  }
  // Marsaglia's polar method: (u, v) uniform in the unit disc (less the origin); then
  // u * f and v * f with f = sqrt(-2 ln s / s) are two independent standard normals.
  double u, v, s;
  do {
    u = 2.0 * Uniform() - 1.0;
    v = 2.0 * Uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * std::log(s) / s);
  cached_normal_ = v * f;
  has_cached_normal_ = true;
  return u * f;
}

}  // namespace hotfire::sim
