#include "hotfire/journal/record_codec.h"

#include <cstddef>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "hotfire/journal/crc32c.h"

namespace hotfire::journal {

namespace {

void PutU32Le(uint32_t v, char* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((v >> (8 * i)) & 0xFFu);
}

uint32_t GetU32Le(const char* in) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<unsigned char>(in[i])) << (8 * i);
  return v;
}

uint32_t MaskedFrameCrc(std::string_view length_bytes, std::string_view payload) {
  return MaskCrc(Crc32cExtend(Crc32c(length_bytes), payload));
}

std::string HexBytes(std::string_view bytes) {
  return absl::StrJoin(bytes, " ", [](std::string* out, char c) {
    absl::StrAppendFormat(out, "%02x", static_cast<unsigned char>(c));
  });
}

uint32_t Version(std::string_view header) {
  return (static_cast<uint32_t>(static_cast<unsigned char>(header[5])) << 16) |
         (static_cast<uint32_t>(static_cast<unsigned char>(header[6])) << 8) |
         static_cast<uint32_t>(static_cast<unsigned char>(header[7]));
}

// Where the good records end, how many there are and, if the input does not end there, why.
struct Scan {
  size_t good_end = 0;
  size_t count = 0;
  std::string problem;
};

Scan ScanFrames(std::string_view in) {
  Scan scan;
  size_t pos = static_cast<size_t>(kFileHeaderBytes);
  while (pos < in.size()) {
    const size_t left = in.size() - pos;
    const auto where = [&] { return absl::StrCat("record ", scan.count, " at byte ", pos, ": "); };
    if (left < static_cast<size_t>(kFrameHeaderBytes)) {
      scan.problem = absl::StrCat(where(), "torn frame header: ", left, " of ", kFrameHeaderBytes, " bytes");
      break;
    }
    const uint32_t length = GetU32Le(in.data() + pos);
    if (length > kMaxRecordBytes) {
      scan.problem = absl::StrCat(where(), "length ", length, " is above the limit of ", kMaxRecordBytes, " bytes");
      break;
    }
    const size_t frame = static_cast<size_t>(kFrameHeaderBytes) + length;  // no overflow: length <= 64 MiB
    if (left < frame) {
      scan.problem = absl::StrCat(where(), "torn record: ", left, " of ", frame, " bytes");
      break;
    }
    const uint32_t stored = GetU32Le(in.data() + pos + 4);
    const uint32_t computed = MaskedFrameCrc(in.substr(pos, 4), in.substr(pos + kFrameHeaderBytes, length));
    if (stored != computed) {
      scan.problem = absl::StrFormat("%schecksum mismatch (stored 0x%08x, computed 0x%08x)", where(), stored, computed);
      break;
    }
    pos += frame;
    ++scan.count;
  }
  scan.good_end = pos;
  return scan;
}

}  // namespace

void AppendRecord(std::string_view payload, std::string* out) {
  char header[kFrameHeaderBytes];
  PutU32Le(static_cast<uint32_t>(payload.size()), header);
  PutU32Le(MaskedFrameCrc(std::string_view(header, 4), payload), header + 4);
  out->append(header, sizeof(header));
  out->append(payload);
}

void SealRecord(size_t frame_start, std::string* out) {
  char* const frame = out->data() + frame_start;
  const std::string_view payload(frame + kFrameHeaderBytes, out->size() - frame_start - kFrameHeaderBytes);
  PutU32Le(static_cast<uint32_t>(payload.size()), frame);
  PutU32Le(MaskedFrameCrc(std::string_view(frame, 4), payload), frame + 4);
}

uint32_t MaskedFrameCrc(uint32_t length, std::initializer_list<std::string_view> pieces) {
  char length_bytes[4];
  PutU32Le(length, length_bytes);
  uint32_t crc = Crc32c(std::string_view(length_bytes, 4));
  for (std::string_view piece : pieces) crc = Crc32cExtend(crc, piece);
  return MaskCrc(crc);
}

std::string EncodeRecord(std::string_view payload) {
  std::string out;
  out.reserve(kFrameHeaderBytes + payload.size());
  AppendRecord(payload, &out);
  return out;
}

absl::StatusOr<DecodedLog> DecodeLog(std::string_view file_bytes) {
  DecodedLog log;
  log.file_bytes = static_cast<int64_t>(file_bytes.size());
  if (file_bytes.empty()) return log;

  const std::string_view header = file_bytes.substr(0, kFileHeader.size());
  if (header.size() < kFileHeader.size() && kFileHeader.substr(0, header.size()) == header) {
    log.tail_problem = absl::StrCat("torn file header: ", header.size(), " of ", kFileHeaderBytes, " bytes");
    return log;
  }
  if (header.size() < kFileHeader.size() || header.substr(0, kFileMagic.size()) != kFileMagic) {
    return absl::DataLossError(absl::StrCat("not a Hotfire session log: its first ", header.size(), " bytes are ",
                                            HexBytes(header), ", expected ", HexBytes(kFileHeader),
                                            " (\"HFLOG\" then version ", Version(kFileHeader), ")"));
  }
  if (header != kFileHeader) {
    return absl::InvalidArgumentError(absl::StrCat("session log format version ", Version(header),
                                                   " is not supported (this build reads version ",
                                                   Version(kFileHeader), ")"));
  }

  // Two passes: the first checks every frame and finds where the good ones end, so that the
  // second reserves exactly once and copies only bytes that are really there.
  const Scan scan = ScanFrames(file_bytes);
  log.records.reserve(scan.count);
  for (size_t pos = static_cast<size_t>(kFileHeaderBytes); pos < scan.good_end;) {
    const uint32_t length = GetU32Le(file_bytes.data() + pos);
    log.records.emplace_back(file_bytes.substr(pos + kFrameHeaderBytes, length));
    pos += kFrameHeaderBytes + length;
  }
  log.good_bytes = static_cast<int64_t>(scan.good_end);
  log.tail_problem = scan.problem;
  return log;
}

}  // namespace hotfire::journal
