// The byte layout of a session log (docs/durability.md, "The session log's file format"):
// encoding one record, and decoding a whole file up to its first bad record.
//
//   file   := kFileHeader frame*
//   frame  := length:u32le  masked_crc:u32le  payload[length]
//   masked_crc = MaskCrc(Crc32c(length's 4 bytes + payload))        (crc32c.h)
//
// Payloads are opaque bytes (hotfired stores serialised protobuf messages). The checksum covers
// the length too, so a damaged length is caught like a damaged payload, and a zero-filled tail
// (a file extended but never written, after a power loss) is not read as empty records: an
// all-zero frame header fails its checksum. A record is whole or it is not there; there is no
// resynchronisation past a bad record, because a log is only ever appended to, so a bad record
// is the end of what was written (a torn tail) or damage after which nothing can be trusted.
//
// Pure functions: thread-safe.
#ifndef HOTFIRE_JOURNAL_RECORD_CODEC_H_
#define HOTFIRE_JOURNAL_RECORD_CODEC_H_

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace hotfire::journal {

// The first 8 bytes of every log: magic "HFLOG", then the format version, 1, as a 3-byte
// big-endian number.
inline constexpr std::string_view kFileHeader{"HFLOG\0\0\1", 8};
inline constexpr std::string_view kFileMagic = kFileHeader.substr(0, 5);
inline constexpr int64_t kFileHeaderBytes = static_cast<int64_t>(kFileHeader.size());

// Length and masked CRC before each payload.
inline constexpr int64_t kFrameHeaderBytes = 8;

// The largest payload a record may hold; a length field above it is corruption (and it bounds
// what a damaged length can make a reader wait for).
inline constexpr uint32_t kMaxRecordBytes = 64u << 20;

// One frame (length, masked CRC, payload), without the file header. Precondition:
// payload.size() <= kMaxRecordBytes (LogWriter::Append checks it; a longer payload would be
// written with a length the decoder rejects).
std::string EncodeRecord(std::string_view payload);

// EncodeRecord(payload) appended to *out.
void AppendRecord(std::string_view payload, std::string* out);

// For a payload serialised straight into the buffer (no copy): *out holds, from
// `frame_start`, kFrameHeaderBytes bytes of any value and then the payload, to its end; this
// writes the frame header (length, masked CRC) over those bytes, so that out[frame_start, end)
// == EncodeRecord(payload). Precondition: the payload is at most kMaxRecordBytes.
void SealRecord(size_t frame_start, std::string* out);

// The masked CRC of a frame whose payload is the concatenation of `pieces` (length included, as
// in the frame): what a writer that gathers a payload from several buffers stores.
uint32_t MaskedFrameCrc(uint32_t length, std::initializer_list<std::string_view> pieces);

struct DecodedLog {
  std::vector<std::string> records;  // the payloads of the good records, in file order
  // Offset just past the last good record, counting the header: what a writer keeps when it
  // cuts the bad tail (LogWriter::OpenForAppend). 0 for an empty file or a torn file header.
  int64_t good_bytes = 0;
  int64_t file_bytes = 0;  // the size of the input; file_bytes - good_bytes bytes are bad
  // Empty when the input ends cleanly at a record boundary (or is empty); otherwise what is
  // wrong with the first bad record, which is numbered from 0 (= records.size()) and placed by
  // the byte offset of its frame in the file:
  //   "torn file header: 5 of 8 bytes"
  //   "record 3 at byte 4104: torn frame header: 6 of 8 bytes"
  //   "record 3 at byte 4104: torn record: 7 of 20 bytes"          (frame header + payload)
  //   "record 3 at byte 4104: length 4294967295 is above the limit of 67108864 bytes"
  //   "record 3 at byte 4104: checksum mismatch (stored 0x1234abcd, computed 0x89ef0123)"
  // (the CRCs as masked, the form stored in the file).
  std::string tail_problem;
};

// Decodes a whole log file's bytes. An empty input is an empty log (a file created but never
// written, or cut to nothing). The header is checked first: an input of 1 to 7 bytes that is a
// prefix of kFileHeader is a torn header (no records, good_bytes 0, tail_problem says so);
// otherwise a header that is wrong is an error, and the only one:
//   DATA_LOSS         "not a Hotfire session log: its first 8 bytes are 48 45 4c 4c 4f 00 00 01,
//                      expected 48 46 4c 4f 47 00 00 01 (\"HFLOG\" then version 1)"
//   INVALID_ARGUMENT  "session log format version 2 is not supported (this build reads version 1)"
// A bad tail is not an error: decoding stops at the first bad record (torn frame header, length
// above kMaxRecordBytes, torn payload, checksum mismatch) and reports it in tail_problem.
//
// Never reads outside the input. Memory: the payloads' bytes (at most the input's size) plus
// one std::string per record, reserved once after a first pass has found the good records, so
// a damaged length never makes it allocate.
absl::StatusOr<DecodedLog> DecodeLog(std::string_view file_bytes);

}  // namespace hotfire::journal

#endif  // HOTFIRE_JOURNAL_RECORD_CODEC_H_
