// A portable pseudo-random generator for the simulator: the same seed gives the same sequence on
// every platform and standard library.
//
// Why not <random>: the engines are specified, but std::uniform_real_distribution and
// std::normal_distribution are implementation-defined, so libstdc++ and libc++ (or two versions of
// one) may give different runs for one seed. Here every step is written down:
//   - SplitMix64 (Steele, Lea, Flood 2014; Vigna's public-domain reference) expands a 64-bit seed
//     into the generator's 256-bit state, as the xoshiro authors recommend;
//   - xoshiro256** 1.0 (Blackman and Vigna 2018) makes the 64-bit outputs;
//   - Uniform() takes the top 53 bits: (x >> 11) * 2^-53, exact in a double, in [0, 1);
//   - Normal() is Marsaglia's polar method (no trigonometry), caching the second deviate.
// Integer steps are bit-exact everywhere. Normal() uses std::log and std::sqrt: sqrt is exact
// (correctly rounded) under IEEE 754; log is what the C library gives. glibc's log is accurate to
// < 1 ulp and is what our runs are made with, but it is not guaranteed correctly rounded (and
// glibc picks an FMA build of it on CPUs that have FMA), so another libm could, rarely, change the
// last bit of a deviate; the accept/reject sequence of the polar method uses no libm call.
//
// Units: none. Value type, not thread-safe (each thread or purpose owns its own generator; see
// ForStream for independent streams from one seed).
#ifndef HOTFIRE_SIM_RANDOM_H_
#define HOTFIRE_SIM_RANDOM_H_

#include <array>
#include <cstdint>

namespace hotfire::sim {

// SplitMix64: a 64-bit counter passed through a bijective mixer. Used for seeding.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next();

 private:
  uint64_t state_;
};

class Random {
 public:
  // State = the first four SplitMix64 outputs for `seed`.
  explicit Random(uint64_t seed);
  // An explicit state (for test vectors). An all-zero state is a fixed point of xoshiro: it is
  // replaced by the state for seed 0.
  static Random FromState(const std::array<uint64_t, 4>& state);
  // Generator number `stream` for a run seeded with `seed`: seeded with
  // SplitMix64(seed).Next() XOR SplitMix64(~stream).Next(), so streams of one seed are unrelated
  // sequences (not shifted copies of one another) and a purpose keeps its numbers whatever the
  // other purposes draw.
  static Random ForStream(uint64_t seed, uint64_t stream);

  uint64_t NextU64();  // xoshiro256**
  double Uniform();    // [0, 1), 53 random bits
  double Normal();     // standard normal N(0, 1)

 private:
  Random() = default;
  std::array<uint64_t, 4> s_{};
  double cached_normal_ = 0.0;
  bool has_cached_normal_ = false;
};

}  // namespace hotfire::sim

#endif  // HOTFIRE_SIM_RANDOM_H_
