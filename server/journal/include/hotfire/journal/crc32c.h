// CRC-32C (Castagnoli): the checksum of every session-log record, and its mask.
//
// The CRC is the reflected CRC-32 with polynomial 0x1EDC6F41 (reversed 0x82F63B78), initial
// value 0xFFFFFFFF and final XOR 0xFFFFFFFF: the one of iSCSI (RFC 3720, section B.4), ext4
// and LevelDB. Check value: Crc32c("123456789") == 0xE3069283. It detects every burst error
// of up to 32 bits, so any single damaged byte in a record.
//
// Written by hand because Debian 12's Abseil (20220623) has no absl::crc32c yet: on x86-64
// processors with SSE 4.2 (checked at run time) the crc32 instruction, 8 bytes at a time (about
// 15 GB/s here); elsewhere a 256-entry table built at compile time (about 0.6 GB/s). Recovery
// checks every byte of every log, so the difference is seconds at start (docs/durability.md).
//
// Pure functions of their arguments: thread-safe.
#ifndef HOTFIRE_JOURNAL_CRC32C_H_
#define HOTFIRE_JOURNAL_CRC32C_H_

#include <cstdint>
#include <string_view>

namespace hotfire::journal {

// The CRC-32C of `data`.
uint32_t Crc32c(std::string_view data);

// The CRC-32C of A + `data`, given crc == Crc32c(A): Crc32cExtend(Crc32c(a), b) ==
// Crc32c(a + b), and Crc32cExtend(0, b) == Crc32c(b).
uint32_t Crc32cExtend(uint32_t crc, std::string_view data);

// The same with the table, whatever the processor: the reference the fast path is tested against.
uint32_t Crc32cExtendPortable(uint32_t crc, std::string_view data);

// The stored form of a CRC (LevelDB's mask): rotated right by 15 bits plus a constant. A CRC
// computed over bytes that themselves contain CRCs (a log copied into a record, a file of
// frames checksummed whole) is then not trivially related to them. UnmaskCrc(MaskCrc(c)) == c.
inline constexpr uint32_t kCrcMaskDelta = 0xA282EAD8u;
constexpr uint32_t MaskCrc(uint32_t crc) { return ((crc >> 15) | (crc << 17)) + kCrcMaskDelta; }
constexpr uint32_t UnmaskCrc(uint32_t masked) {
  const uint32_t rotated = masked - kCrcMaskDelta;
  return (rotated >> 17) | (rotated << 15);
}

}  // namespace hotfire::journal

#endif  // HOTFIRE_JOURNAL_CRC32C_H_
