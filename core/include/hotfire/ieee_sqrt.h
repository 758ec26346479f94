// IeeeSqrt: the square root of the per-sample path (the std delta of Eq. 8, q^0.125 and the
// backward-Euler step of Eq. 6, the RLS regressor of Eq. 5).
//
// The same correctly rounded IEEE 754 square root as std::sqrt, bit for bit (on x86-64 both are
// the sqrtsd instruction), but without std::sqrt's errno path: with math errno on (GCC's
// default, which the build keeps), every std::sqrt is followed by a comparison and a branch to
// the library call that sets errno for a negative argument, which the compiler cannot prove
// dead. Like std::sqrt, IeeeSqrt(x) is NaN for x < 0; it never sets errno.
//
// A pure function on a double: thread-safe, no state.
#ifndef HOTFIRE_IEEE_SQRT_H_
#define HOTFIRE_IEEE_SQRT_H_

#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace hotfire {

inline double IeeeSqrt(double x) {
#if defined(__SSE2__)
  const __m128d v = _mm_set_sd(x);
  return _mm_cvtsd_f64(_mm_sqrt_sd(v, v));
#else
  return std::sqrt(x);
#endif
}

}  // namespace hotfire

#endif  // HOTFIRE_IEEE_SQRT_H_
