#include "hotfire/journal/crc32c.h"

#include <array>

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

}  // namespace

uint32_t Crc32cExtend(uint32_t crc, std::string_view data) {
  uint32_t r = ~crc;
  for (const char c : data) r = kTable[(r ^ static_cast<unsigned char>(c)) & 0xFFu] ^ (r >> 8);
  return ~r;
}

uint32_t Crc32c(std::string_view data) { return Crc32cExtend(0, data); }

}  // namespace hotfire::journal
