#include "hotfire/formats/csv_recording_parser.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <map>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace hotfire::formats {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::string_view kByteOrderMark = "\xEF\xBB\xBF";

std::string Quoted(std::string_view cell) { return absl::StrCat("'", QuoteForError(cell), "'"); }

}  // namespace

absl::StatusOr<CsvRecordingParser> CsvRecordingParser::Create(std::string source_name, RecordingOptions options) {
  if (options.max_line_bytes < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_line_bytes must be at least 1, got ", options.max_line_bytes));
  }
  if (!options.timezone.empty()) {  // an unknown zone is refused now, not at the first datetime
    absl::StatusOr<RecordingTimeParser> probe =
        RecordingTimeParser::Create(TimeColumnKind::kDatetime, options.timezone, false);
    if (!probe.ok()) return probe.status();
  }
  return CsvRecordingParser(std::move(source_name), std::move(options));
}

CsvRecordingParser::CsvRecordingParser(std::string source_name, RecordingOptions options)
    : source_name_(std::move(source_name)), options_(std::move(options)) {}

absl::Status CsvRecordingParser::Fail(absl::Status status) {
  if (error_.ok()) error_ = status;
  return status;
}

absl::Status CsvRecordingParser::LineTooLong(int64_t line) const {
  // The same words wherever the input was split, so no guess from the scanner's state.
  return CsvError(source_name_, line, 1,
                  absl::StrCat("line is longer than the limit of ", options_.max_line_bytes,
                               " bytes (not a text recording? or a quoted cell whose closing '\"' is missing)"));
}

absl::Status CsvRecordingParser::Feed(std::string_view bytes) {
  if (!error_.ok()) return error_;
  if (finished_) return absl::FailedPreconditionError(absl::StrCat(source_name_, ": Feed after Finish"));
  if (at_start_) {
    // A byte-order mark may arrive split: hold the first bytes until they say whether it is one.
    const size_t wanted = std::min(bytes.size(), kByteOrderMark.size() - partial_.size());
    partial_.append(bytes.substr(0, wanted));
    bytes.remove_prefix(wanted);
    if (partial_.size() < kByteOrderMark.size() && kByteOrderMark.substr(0, partial_.size()) == partial_) {
      return absl::OkStatus();
    }
    at_start_ = false;
    std::string head = std::move(partial_);
    partial_.clear();
    if (head.starts_with(kByteOrderMark)) head.erase(0, kByteOrderMark.size());
    if (absl::Status s = Feed(head); !s.ok()) return s;
  }
  while (!bytes.empty()) {
    const size_t end = scanner_.FindEnd(bytes);
    const size_t taken = end == std::string_view::npos ? bytes.size() : end;
    // +1: a '\r' before the '\n' does not count.
    if (partial_.size() + taken > static_cast<uint64_t>(options_.max_line_bytes) + 1) {
      return Fail(LineTooLong(next_line_));
    }
    if (end == std::string_view::npos) {
      partial_.append(bytes);
      return absl::OkStatus();
    }
    absl::Status status;
    if (partial_.empty()) {
      status = TakeRecord(bytes.substr(0, end));
    } else {
      partial_.append(bytes.substr(0, end));
      status = TakeRecord(partial_);
      partial_.clear();
    }
    if (!status.ok()) return status;
    bytes.remove_prefix(end + 1);
  }
  return absl::OkStatus();
}

absl::Status CsvRecordingParser::Finish() {
  if (!error_.ok()) return error_;
  if (finished_) return absl::OkStatus();
  if (at_start_) {  // fewer than three bytes, all of them a byte-order mark's beginning
    at_start_ = false;
    std::string head = std::move(partial_);
    partial_.clear();
    if (absl::Status s = Feed(head); !s.ok()) return s;
  }
  finished_ = true;
  if (!partial_.empty()) {
    const std::string last = std::move(partial_);
    partial_.clear();
    if (absl::Status s = TakeRecord(last); !s.ok()) return s;
  }
  if (!header_read_) return Fail(CsvError(source_name_, 1, 1, "empty file: expected a header line"));
  if (rows_parsed_ == 0) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(
        source_name_, ": no samples: the recording has a header (line ", header_line_, ") but no data line")));
  }
  return absl::OkStatus();
}

absl::Status CsvRecordingParser::TakeRecord(std::string_view record) {
  const int64_t line = next_line_;
  // A record spans more than one line only through line breaks inside quoted cells.
  next_line_ += 1;
  if (std::memchr(record.data(), '"', record.size()) != nullptr) {
    next_line_ += std::count(record.begin(), record.end(), '\n');
  }
  if (!record.empty() && record.back() == '\r') record.remove_suffix(1);
  if (static_cast<int64_t>(record.size()) > options_.max_line_bytes) return Fail(LineTooLong(line));
  if (record.empty()) return absl::OkStatus();
  absl::Status status = header_read_ ? ParseRow(record, line) : ParseHeader(record, line);
  return status.ok() ? status : Fail(std::move(status));
}

absl::Status CsvRecordingParser::ParseHeader(std::string_view record, int64_t line) {
  CsvSplitError split_error;
  // ';' when the header splits on one outside quotes into several names (SKAB's files), else ','.
  separator_ = SplitQuotedCsvFields(record, ';', &fields_, &unescaped_, &split_error) && fields_.size() > 1 ? ';' : ',';
  if (separator_ == ',' && !SplitQuotedCsvFields(record, ',', &fields_, &unescaped_, &split_error)) {
    return CsvError(source_name_, line, static_cast<int64_t>(split_error.field + 1), split_error.reason);
  }
  scanner_.set_separators(std::string_view(&separator_, 1));

  const std::optional<TimeColumnKind> kind = TimeColumnKindFromName(fields_[0]);
  if (!kind.has_value()) {
    return CsvError(source_name_, line, 1,
                    absl::StrCat("first column must be time_ns, time_s or datetime, got ", Quoted(fields_[0])));
  }
  std::map<std::string_view, size_t> seen;
  std::vector<std::string> names;
  for (size_t c = 0; c < fields_.size(); ++c) {
    if (fields_[c].empty()) {
      return CsvError(source_name_, line, static_cast<int64_t>(c + 1), "empty column name");
    }
    const auto [it, inserted] = seen.emplace(fields_[c], c + 1);
    if (!inserted) {
      return CsvError(source_name_, line, static_cast<int64_t>(c + 1),
                      absl::StrFormat("duplicate column name %s (also column %d)", Quoted(fields_[c]), it->second));
    }
    if (c > 0) names.emplace_back(fields_[c]);
  }
  absl::StatusOr<RecordingTimeParser> time_parser =
      RecordingTimeParser::Create(*kind, options_.timezone, separator_ == ';');
  if (!time_parser.ok()) return time_parser.status();
  time_parser_.emplace(*std::move(time_parser));
  time_column_ = std::string(fields_[0]);
  channel_names_ = std::move(names);
  pending_.Clear();
  pending_.columns.resize(channel_names_.size());
  header_line_ = line;
  header_read_ = true;
  return absl::OkStatus();
}

absl::Status CsvRecordingParser::ParseRow(std::string_view record, int64_t line) {
  CsvSplitError split_error;
  if (!SplitQuotedCsvFields(record, separator_, &fields_, &unescaped_, &split_error)) {
    return CsvError(source_name_, line, static_cast<int64_t>(split_error.field + 1), split_error.reason);
  }
  const size_t width = channel_names_.size() + 1;
  if (absl::Status s = CheckCsvFieldCount(source_name_, line, fields_.size(), width); !s.ok()) return s;
  int64_t t = 0;
  std::string reason;
  if (!time_parser_->Parse(fields_[0], last_time_ns_, &t, &reason)) {
    return CsvError(source_name_, line, 1, absl::StrCat(Quoted(fields_[0]), " ", reason));
  }
  if (time_parser_->assumed_utc() && !warned_utc_) {
    warned_utc_ = true;
    warnings_.push_back(absl::StrCat(
        source_name_, ":", line, ": times without a UTC offset are read as UTC; if they are local time, give "
        "their zone (--timezone with an IANA name such as Europe/Paris) or write them with an offset "
        "(\"+02:00\" or \"Z\")"));
  }
  if (last_time_ns_.has_value() && t <= *last_time_ns_) {
    return CsvError(source_name_, line, 1,
                    absl::StrFormat("time %s (%d ns) is not after the previous sample's (%d ns, line %d)",
                                    Quoted(fields_[0]), t, *last_time_ns_, last_row_line_));
  }
  // Every cell is checked before anything is appended, so a bad line adds nothing.
  const size_t first_new = pending_.time_ns.size();
  for (size_t c = 1; c < width; ++c) {
    double value = kNaN;
    if (!fields_[c].empty() && !ParseCsvDecimal(fields_[c], separator_, &value)) {
      for (size_t k = 1; k < c; ++k) pending_.columns[k - 1].resize(first_new);
      const bool both_marks = separator_ == ';' && fields_[c].find(',') != std::string_view::npos &&
                              fields_[c].find('.') != std::string_view::npos;
      return CsvError(source_name_, line, static_cast<int64_t>(c + 1),
                      absl::StrCat(Quoted(fields_[c]), " is not a number",
                                   both_marks ? " (the decimal mark is ',' or '.', not both: thousands "
                                                "separators are not read)"
                                              : ""));
    }
    pending_.columns[c - 1].push_back(value);
  }
  pending_.time_ns.push_back(t);
  last_time_ns_ = t;
  last_row_line_ = line;
  ++rows_parsed_;
  return absl::OkStatus();
}

int64_t CsvRecordingParser::TakeRows(SampleBlock* block) {
  std::swap(*block, pending_);
  pending_.Clear();  // keeps the capacity `block` had
  pending_.columns.resize(channel_names_.size());
  block->columns.resize(channel_names_.size());
  return block->size();
}

int64_t CsvRecordingParser::TakeRows(SampleBlock* block, int64_t max_rows) {
  if (pending_.size() <= max_rows) return TakeRows(block);
  const auto n = static_cast<std::ptrdiff_t>(std::max<int64_t>(max_rows, 1));
  block->Clear();
  block->columns.resize(channel_names_.size());
  block->time_ns.assign(pending_.time_ns.begin(), pending_.time_ns.begin() + n);
  pending_.time_ns.erase(pending_.time_ns.begin(), pending_.time_ns.begin() + n);
  for (size_t c = 0; c < channel_names_.size(); ++c) {
    std::vector<double>& from = pending_.columns[c];
    block->columns[c].assign(from.begin(), from.begin() + n);
    from.erase(from.begin(), from.begin() + n);
  }
  return n;
}

std::vector<std::string> CsvRecordingParser::TakeWarnings() { return std::exchange(warnings_, {}); }

}  // namespace hotfire::formats
