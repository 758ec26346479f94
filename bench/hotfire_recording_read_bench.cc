// hotfire_recording_read_bench: read time and peak memory of one recording, HDF5 through
// OpenRecording in blocks, CSV through ReadRecordingCsv whole or, with --csv_blocks, through
// OpenRecording in blocks (docs/recordings.md, "Reading speed and memory"). Run one reading per
// process so that its peak RSS is its own:
//
//   hotfire_recording_read_bench --generate_rows 50000000 --h5 /tmp/big.h5 --csv /tmp/big.csv
//   hotfire_recording_read_bench --read /tmp/big.h5 [--block_rows 65536]
//   hotfire_recording_read_bench --read /tmp/big.csv [--csv_blocks]
//
// --generate_rows writes the same samples to both files (either may be left out): time_ns at
// 1 kHz and --channels float64 channels of a deterministic pseudo-random walk; the HDF5 file in
// layout (a), chunked by --chunk_rows rows (65536 by default, --gzip compresses), the CSV in
// shortest round-trip form, so both read back the same doubles. --read prints rows, seconds,
// peak RSS and a checksum of every value, which must agree between the formats.
#include <hdf5.h>
#include <sys/resource.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "hotfire/formats/csv_text.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/recording_hdf5.h"
#include "hotfire/formats/recording_reader.h"

ABSL_FLAG(int64_t, generate_rows, 0, "write a recording of this many samples to --h5 and --csv");
ABSL_FLAG(int32_t, channels, 4, "channels of the generated recording");
ABSL_FLAG(std::string, h5, "", "HDF5 file to generate");
ABSL_FLAG(std::string, csv, "", "CSV file to generate");
ABSL_FLAG(std::string, read, "", "recording to read and time (.h5[:/group] or .csv)");
ABSL_FLAG(int64_t, block_rows, 65536, "rows per Read (HDF5, or CSV with --csv_blocks)");
ABSL_FLAG(int64_t, chunk_rows, 65536, "rows per HDF5 chunk of the generated file");
ABSL_FLAG(bool, gzip, false, "compress the generated HDF5 datasets (deflate level 4)");
ABSL_FLAG(bool, csv_blocks, false, "read a CSV through OpenRecording in blocks instead of ReadRecordingCsv");

namespace {

constexpr int64_t kChunkRows = 65536;

// The walk's state: an LCG and each channel's last value, carried from one chunk to the next.
struct Walk {
  uint64_t state = 42;
  std::vector<double> values;
};

// Fills rows [first, first + time.size()): deterministic, so both files agree.
void Generate(int64_t first, std::vector<int64_t>& time, std::vector<std::vector<double>>& columns, Walk& walk) {
  walk.values.resize(columns.size(), 1e5);
  for (size_t i = 0; i < time.size(); ++i) {
    time[i] = (first + static_cast<int64_t>(i)) * 1'000'000;
    for (size_t c = 0; c < columns.size(); ++c) {
      walk.state = walk.state * 6364136223846793005ull + 1442695040888963407ull;
      walk.values[c] += static_cast<double>(walk.state >> 11) * 0x1.0p-53 - 0.5;
      columns[c][i] = walk.values[c];
    }
  }
}

int GenerateFiles(int64_t rows, int channels, const std::string& h5_path, const std::string& csv_path) {
  hid_t file = -1;
  std::vector<hid_t> datasets;
  if (!h5_path.empty()) {
    file = H5Fcreate(h5_path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[1] = {static_cast<hsize_t>(rows)};
    const hsize_t chunk[1] = {static_cast<hsize_t>(std::min(rows, absl::GetFlag(FLAGS_chunk_rows)))};
    hid_t space = H5Screate_simple(1, dims, nullptr);
    hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    if (rows > 0) H5Pset_chunk(create, 1, chunk);
    if (rows > 0 && absl::GetFlag(FLAGS_gzip)) H5Pset_deflate(create, 4);
    datasets.push_back(H5Dcreate2(file, "time_ns", H5T_STD_I64LE, space, H5P_DEFAULT, create, H5P_DEFAULT));
    for (int c = 0; c < channels; ++c) {
      datasets.push_back(H5Dcreate2(file, absl::StrCat("ch", c).c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT,
                                    create, H5P_DEFAULT));
    }
    H5Pclose(create);
    H5Sclose(space);
  }
  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path, std::ios::binary | std::ios::trunc);
    csv << "time_ns";
    for (int c = 0; c < channels; ++c) csv << ",ch" << c;
    csv << "\n";
  }
  Walk walk;
  std::vector<int64_t> time;
  std::vector<std::vector<double>> columns(static_cast<size_t>(channels));
  std::string text;
  for (int64_t first = 0; first < rows; first += kChunkRows) {
    const int64_t count = std::min(kChunkRows, rows - first);
    time.resize(static_cast<size_t>(count));
    for (auto& column : columns) column.resize(static_cast<size_t>(count), 0.0);
    Generate(first, time, columns, walk);
    if (file >= 0) {
      const hsize_t start[1] = {static_cast<hsize_t>(first)};
      const hsize_t size[1] = {static_cast<hsize_t>(count)};
      hid_t memory = H5Screate_simple(1, size, nullptr);
      for (size_t d = 0; d < datasets.size(); ++d) {
        hid_t space = H5Dget_space(datasets[d]);
        H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, size, nullptr);
        if (d == 0) {
          H5Dwrite(datasets[d], H5T_NATIVE_INT64, memory, space, H5P_DEFAULT, time.data());
        } else {
          H5Dwrite(datasets[d], H5T_NATIVE_DOUBLE, memory, space, H5P_DEFAULT, columns[d - 1].data());
        }
        H5Sclose(space);
      }
      H5Sclose(memory);
    }
    if (csv.is_open()) {
      text.clear();
      for (size_t i = 0; i < time.size(); ++i) {
        hotfire::formats::AppendCsvInt64(time[i], &text);
        for (const auto& column : columns) {
          text.push_back(',');
          hotfire::formats::AppendCsvDouble(column[i], &text);
        }
        text.push_back('\n');
      }
      csv << text;
    }
  }
  for (hid_t dataset : datasets) H5Dclose(dataset);
  if (file >= 0) H5Fclose(file);
  if (csv.is_open()) csv.close();
  std::printf("generated %lld rows x %d channels\n", static_cast<long long>(rows), channels);
  return csv.fail() ? 1 : 0;
}

// Sums every value column by column in row order (and xors the times), the same in both formats.
struct Checksum {
  std::vector<double> sums;
  uint64_t times = 0;
  void Add(const std::vector<int64_t>& time, const std::vector<std::vector<double>>& columns, size_t count) {
    sums.resize(columns.size(), 0.0);
    for (size_t i = 0; i < count; ++i) times ^= std::bit_cast<uint64_t>(time[i]) * 0x9E3779B97F4A7C15ull;
    for (size_t c = 0; c < columns.size(); ++c) {
      for (size_t i = 0; i < count; ++i) sums[c] += columns[c][i];
    }
  }
  std::string ToString() const {
    std::string out = absl::StrCat(absl::Hex(times));
    for (double sum : sums) absl::StrAppend(&out, " ", absl::Hex(std::bit_cast<uint64_t>(sum)));
    return out;
  }
};

int Read(const std::string& path, int64_t block_rows) {
  const auto start = std::chrono::steady_clock::now();
  Checksum checksum;
  int64_t rows = 0;
  if (hotfire::formats::IsHdf5Path(path) || absl::GetFlag(FLAGS_csv_blocks)) {
    auto reader = hotfire::formats::OpenRecording(path);
    if (!reader.ok()) {
      std::fprintf(stderr, "%s\n", std::string(reader.status().message()).c_str());
      return 1;
    }
    hotfire::formats::SampleBlock block;
    while (true) {
      absl::StatusOr<int64_t> n = (*reader)->Read(block_rows, &block);
      if (!n.ok()) {
        std::fprintf(stderr, "%s\n", std::string(n.status().message()).c_str());
        return 1;
      }
      if (*n == 0) break;
      checksum.Add(block.time_ns, block.columns, static_cast<size_t>(*n));
      rows += *n;
    }
  } else {
    absl::StatusOr<hotfire::Recording> recording = hotfire::formats::ReadRecordingCsv(path);
    if (!recording.ok()) {
      std::fprintf(stderr, "%s\n", std::string(recording.status().message()).c_str());
      return 1;
    }
    rows = recording->size();
    checksum.Add(recording->time_ns, recording->columns, static_cast<size_t>(rows));
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("%s: %lld rows in %.2f s (%.1f M rows/s), peak RSS %.1f MiB, checksum %s\n", path.c_str(),
              static_cast<long long>(rows), seconds, rows / seconds / 1e6, usage.ru_maxrss / 1024.0,
              checksum.ToString().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  absl::ParseCommandLine(argc, argv);
  if (absl::GetFlag(FLAGS_generate_rows) > 0) {
    return GenerateFiles(absl::GetFlag(FLAGS_generate_rows), absl::GetFlag(FLAGS_channels), absl::GetFlag(FLAGS_h5),
                         absl::GetFlag(FLAGS_csv));
  }
  if (!absl::GetFlag(FLAGS_read).empty()) return Read(absl::GetFlag(FLAGS_read), absl::GetFlag(FLAGS_block_rows));
  std::fprintf(stderr, "usage: hotfire_recording_read_bench --generate_rows N --h5 F --csv F | --read F\n");
  return 2;
}
