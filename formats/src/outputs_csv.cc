#include "hotfire/formats/outputs_csv.h"

#include <algorithm>
#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/formats/csv_text.h"

namespace hotfire::formats {
namespace {

constexpr size_t kColumnsPerDetector = 12;
constexpr size_t kFlushBytes = 1 << 16;

std::vector<std::string> HeaderColumns(const OutputColumnsSpec& spec) {
  std::vector<std::string> columns = {"time_ns"};
  for (size_t d = 0; d < spec.detector_names.size(); ++d) {
    const std::string& n = spec.detector_names[d];
    const auto& [flag_s1, flag_s2] = spec.flag_names[d];
    for (const std::string_view suffix :
         {std::string_view("residual"), std::string_view("delta"), std::string_view("s1"),
          std::string_view("s2"), std::string_view(flag_s1), std::string_view(flag_s2),
          std::string_view("state"), std::string_view("input_fault"), std::string_view("estimate"),
          std::string_view("nis"), std::string_view("covariance"), std::string_view("delta_at_floor")}) {
      columns.push_back(absl::StrFormat("%s.%s", n, suffix));
    }
  }
  return columns;
}

bool ParseState(std::string_view text, DetectorState* state) {
  for (int v = 0; v <= static_cast<int>(DetectorState::kInputInvalid); ++v) {
    if (text == DetectorStateName(static_cast<DetectorState>(v))) {
      *state = static_cast<DetectorState>(v);
      return true;
    }
  }
  return false;
}

bool ParseFault(std::string_view text, InputFault* fault) {
  for (int v = 0; v < kInputFaultCount; ++v) {
    if (text == InputFaultName(static_cast<InputFault>(v))) {
      *fault = static_cast<InputFault>(v);
      return true;
    }
  }
  return false;
}

}  // namespace

std::string OutputsCsvWriter::HeaderLine(const OutputColumnsSpec& spec) {
  std::string line;
  for (const std::string& column : HeaderColumns(spec)) {
    if (!line.empty()) line.push_back(',');
    line.append(column);
  }
  return line;
}

absl::StatusOr<OutputsCsvWriter> OutputsCsvWriter::Open(const std::string& path,
                                                        OutputColumnsSpec spec) {
  if (spec.flag_names.size() != spec.detector_names.size()) {
    return absl::InvalidArgumentError(absl::StrCat("outputs columns: ", spec.detector_names.size(),
                                                   " detector names but ", spec.flag_names.size(),
                                                   " flag name pairs"));
  }
  for (size_t d = 0; d < spec.detector_names.size(); ++d) {
    for (const auto& [field, name] :
         {std::pair<std::string_view, const std::string&>{"detector_names", spec.detector_names[d]},
          {"flag_names.first", spec.flag_names[d].first},
          {"flag_names.second", spec.flag_names[d].second}}) {
      if (name.empty() || !IsWritableCsvCell(name)) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "outputs columns: %s[%d]: '%s' cannot be part of a CSV column name (empty, or holds "
            "',', ';', a line break or edge spaces)",
            field, d, name));
      }
    }
  }
  std::set<std::string> seen;
  for (const std::string& column : HeaderColumns(spec)) {
    if (!seen.insert(column).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("outputs columns: column '", column, "' would appear twice"));
    }
  }
  absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(path);
  if (!file.ok()) return file.status();
  OutputsCsvWriter writer(*std::move(file), spec.detector_names.size());
  writer.buffer_.append(HeaderLine(spec));  // keeps the capacity reserved in the constructor
  writer.buffer_.push_back('\n');
  return writer;
}

OutputsCsvWriter::OutputsCsvWriter(AtomicTextFile file, size_t detectors)
    : file_(std::move(file)), detectors_(detectors) {
  buffer_.reserve(kFlushBytes + 256 * (detectors_ + 1));
}

void OutputsCsvWriter::Append(int64_t time_ns, std::span<const DetectorOutput> outputs) {
  if (!error_.ok()) return;
  if (outputs.size() != detectors_) {
    error_ = absl::InvalidArgumentError(absl::StrCat(
        "outputs row ", rows_ + 1, " (time ", time_ns, " ns): got ", outputs.size(),
        " detector outputs, the header has ", detectors_));
    return;
  }
  AppendCsvInt64(time_ns, &buffer_);
  for (const DetectorOutput& out : outputs) {
    for (const double v : {out.residual, out.delta, out.s1, out.s2}) {
      buffer_.push_back(',');
      AppendCsvDouble(v, &buffer_);
    }
    buffer_.append(out.flag_s1 ? ",1" : ",0");
    buffer_.append(out.flag_s2 ? ",1" : ",0");
    buffer_.push_back(',');
    buffer_.append(DetectorStateName(out.state));
    buffer_.push_back(',');
    buffer_.append(InputFaultName(out.input_fault));
    for (const double v : {out.estimate, out.nis, out.covariance}) {
      buffer_.push_back(',');
      AppendCsvDouble(v, &buffer_);
    }
    buffer_.append(out.delta_at_floor ? ",1" : ",0");
  }
  buffer_.push_back('\n');
  ++rows_;
  if (buffer_.size() >= kFlushBytes) FlushBuffer();
}

void OutputsCsvWriter::FlushBuffer() {
  file_.Write(buffer_);
  buffer_.clear();
}

absl::Status OutputsCsvWriter::Commit() {
  if (!error_.ok()) {
    file_.Abandon();
    return error_;
  }
  FlushBuffer();
  return file_.Commit();
}

absl::StatusOr<OutputsTable> ParseOutputsCsv(std::string_view text, std::string_view source_name) {
  CsvLineReader lines(text);
  std::string_view line;
  int64_t line_number = 0;
  if (!lines.Next(&line, &line_number)) {
    return CsvError(source_name, 1, 1, "empty file: expected a header starting with time_ns");
  }
  std::vector<std::string_view> fields;
  SplitCsvFields(line, ',', &fields);
  if (fields[0] != "time_ns") {
    return CsvError(source_name, line_number, 1,
                    absl::StrFormat("first column must be time_ns, got '%s'", fields[0]));
  }
  if ((fields.size() - 1) % kColumnsPerDetector != 0) {
    return CsvError(source_name, line_number, static_cast<int64_t>(fields.size()),
                    absl::StrCat("expected time_ns then ", kColumnsPerDetector,
                                 " columns per detector, got ", fields.size(), " columns"));
  }
  OutputsTable table;
  const size_t detectors = (fields.size() - 1) / kColumnsPerDetector;
  for (size_t d = 0; d < detectors; ++d) {
    const size_t base = 1 + d * kColumnsPerDetector;
    const std::string_view first = fields[base];
    constexpr std::string_view kResidual = ".residual";
    if (!first.ends_with(kResidual) || first.size() == kResidual.size()) {
      return CsvError(source_name, line_number, static_cast<int64_t>(base + 1),
                      absl::StrFormat("expected '<detector>.residual', got '%s'", first));
    }
    const std::string name(first.substr(0, first.size() - kResidual.size()));
    const std::string prefix = name + ".";
    std::string flags[2];
    constexpr std::string_view kSuffixes[kColumnsPerDetector] = {
        "residual", "delta", "s1", "s2", "", "", "state", "input_fault", "estimate", "nis",
        "covariance", "delta_at_floor"};
    for (size_t k = 1; k < kColumnsPerDetector; ++k) {
      const std::string_view column = fields[base + k];
      const bool is_flag = k == 4 || k == 5;
      const bool ok = column.starts_with(prefix) &&
                      (is_flag ? column.size() > prefix.size()
                               : column.substr(prefix.size()) == kSuffixes[k]);
      if (!ok) {
        return CsvError(source_name, line_number, static_cast<int64_t>(base + k + 1),
                        absl::StrFormat("expected '%s%s', got '%s'", prefix,
                                        is_flag ? std::string_view("<flag name>") : kSuffixes[k],
                                        column));
      }
      if (is_flag) flags[k - 4] = std::string(column.substr(prefix.size()));
    }
    table.columns.detector_names.push_back(name);
    table.columns.flag_names.emplace_back(flags[0], flags[1]);
  }

  const size_t width = fields.size();
  while (lines.Next(&line, &line_number)) {
    SplitCsvFields(line, ',', &fields);
    if (absl::Status s = CheckCsvFieldCount(source_name, line_number, fields.size(), width); !s.ok()) {
      return s;
    }
    int64_t t = 0;
    if (!ParseCsvInt64(fields[0], &t)) {
      return CsvError(source_name, line_number, 1,
                      absl::StrFormat("'%s' is not an integer number of nanoseconds", fields[0]));
    }
    std::vector<DetectorOutput> row(detectors);
    for (size_t d = 0; d < detectors; ++d) {
      const size_t base = 1 + d * kColumnsPerDetector;
      DetectorOutput& out = row[d];
      const auto column = [&](size_t k) { return static_cast<int64_t>(base + k + 1); };
      double* const doubles[] = {&out.residual, &out.delta,    &out.s1,  &out.s2,
                                 &out.estimate, &out.nis, &out.covariance};
      const size_t double_columns[] = {0, 1, 2, 3, 8, 9, 10};
      for (size_t j = 0; j < std::size(doubles); ++j) {
        const std::string_view cell = fields[base + double_columns[j]];
        if (!ParseCsvDouble(cell, doubles[j])) {
          return CsvError(source_name, line_number, column(double_columns[j]),
                          absl::StrFormat("'%s' is not a number", cell));
        }
      }
      for (size_t k : {size_t{4}, size_t{5}, size_t{11}}) {
        const std::string_view cell = fields[base + k];
        if (cell != "0" && cell != "1") {
          return CsvError(source_name, line_number, column(k),
                          absl::StrFormat("flag '%s' is not 0 or 1", cell));
        }
        (k == 4 ? out.flag_s1 : k == 5 ? out.flag_s2 : out.delta_at_floor) = cell == "1";
      }
      if (!ParseState(fields[base + 6], &out.state)) {
        return CsvError(source_name, line_number, column(6),
                        absl::StrFormat("'%s' is not a detector state", fields[base + 6]));
      }
      if (!ParseFault(fields[base + 7], &out.input_fault)) {
        return CsvError(source_name, line_number, column(7),
                        absl::StrFormat("'%s' is not an input fault", fields[base + 7]));
      }
    }
    table.time_ns.push_back(t);
    table.rows.push_back(std::move(row));
  }
  return table;
}

absl::StatusOr<OutputsTable> ReadOutputsCsv(const std::string& path) {
  absl::StatusOr<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseOutputsCsv(*text, path);
}

}  // namespace hotfire::formats
