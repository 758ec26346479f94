#include "hotfire/journal/crc32c.h"

#include <array>
#include <cstring>

#if defined(__x86_64__)
#include <nmmintrin.h>
#endif

namespace hotfire::journal {

namespace {

constexpr uint32_t kReversedPolynomial = 0x82F63B78u;

// table[b] = the CRC register after shifting the byte b through it, bit by bit (LSB first).
constexpr std::array<uint32_t, 256> MakeTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t b = 0; b < 256; ++b) {
    uint32_t r = b;
    for (int bit = 0; bit < 8; ++bit) r = (r & 1u) ? (r >> 1) ^ kReversedPolynomial : r >> 1;
    table[b] = r;
  }
  return table;
}

constexpr std::array<uint32_t, 256> kTable = MakeTable();
static_assert(kTable[1] == 0xF26B8303u, "CRC-32C table: entry 1 is the polynomial shifted 7 times");
static_assert(kTable[128] == kReversedPolynomial, "CRC-32C table: entry 128 is the polynomial");

#if defined(__x86_64__)
// The crc32 instruction computes this same reflected CRC-32C step (without the inversions).
__attribute__((target("sse4.2"))) uint32_t ExtendSse42(uint32_t r, const unsigned char* p, size_t n) {
  uint64_t r64 = r;
  for (; n >= 8; p += 8, n -= 8) {
    uint64_t word;
    std::memcpy(&word, p, 8);
    r64 = _mm_crc32_u64(r64, word);
  }
  auto r32 = static_cast<uint32_t>(r64);
  for (; n > 0; ++p, --n) r32 = _mm_crc32_u8(r32, *p);
  return r32;
}

bool HasSse42() {
  static const bool has = __builtin_cpu_supports("sse4.2");
  return has;
}
#endif

}  // namespace

uint32_t Crc32cExtendPortable(uint32_t crc, std::string_view data) {
  uint32_t r = ~crc;
  for (const char c : data) r = kTable[(r ^ static_cast<unsigned char>(c)) & 0xFFu] ^ (r >> 8);
  return ~r;
}

uint32_t Crc32cExtend(uint32_t crc, std::string_view data) {
#if defined(__x86_64__)
  if (HasSse42()) return ~ExtendSse42(~crc, reinterpret_cast<const unsigned char*>(data.data()), data.size());
#endif
  return Crc32cExtendPortable(crc, data);
}

uint32_t Crc32c(std::string_view data) { return Crc32cExtend(0, data); }

}  // namespace hotfire::journal
