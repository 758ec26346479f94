#include "hotfire/formats/labels_csv.h"

#include <array>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/formats/csv_text.h"
#include "hotfire/formats/recording_reader.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {
namespace {

constexpr std::array<std::string_view, 4> kHeader = {"start_ns", "end_ns", "kind", "name"};

bool ParseLabelKind(std::string_view text, LabelKind* kind) {
  for (LabelKind candidate : {LabelKind::kFault, LabelKind::kCommandedTransient, LabelKind::kNuisance}) {
    if (text == LabelKindName(candidate)) {
      *kind = candidate;
      return true;
    }
  }
  return false;
}

// The offset of the first control character (a byte below 0x20 other than a tab, or 0x7f) in
// `text`, or npos. A label name is one line of text: a carriage return or an escape in one would
// garble the reports and logs it is printed in, and WriteLabelsCsv could not write it back.
size_t FindControlCharacter(std::string_view text) {
  for (size_t i = 0; i < text.size(); ++i) {
    const auto byte = static_cast<unsigned char>(text[i]);
    if ((byte < 0x20 && byte != '\t') || byte == 0x7f) return i;
  }
  return std::string_view::npos;
}

// Whether ParseLabelsCsv reads `name` back as it is: ',' is the only separator (';' is plain
// text here), cells are trimmed of spaces and tabs, and control characters are refused.
bool IsWritableLabelName(std::string_view name) {
  if (name.find(',') != std::string_view::npos || FindControlCharacter(name) != std::string_view::npos) return false;
  return name.empty() || (name.front() != ' ' && name.front() != '\t' && name.back() != ' ' && name.back() != '\t');
}

}  // namespace

absl::StatusOr<Labels> ParseLabelsCsv(std::string_view text, std::string_view source_name) {
  CsvLineReader lines(text);
  std::string_view line;
  int64_t line_number = 0;
  if (!lines.Next(&line, &line_number)) {
    return CsvError(source_name, 1, 1, "empty file: expected the header 'start_ns,end_ns,kind,name'");
  }
  std::vector<std::string_view> fields;
  SplitCsvFields(line, ',', &fields);
  if (absl::Status header = CheckCsvHeader(source_name, line_number, fields, kHeader); !header.ok()) {
    return header;
  }
  Labels labels;
  while (lines.Next(&line, &line_number)) {
    SplitCsvFields(line, ',', &fields);
    if (absl::Status s = CheckCsvFieldCount(source_name, line_number, fields.size(), kHeader.size()); !s.ok()) {
      return s;
    }
    LabelInterval interval;
    if (absl::Status s = ParseCsvInterval(fields[0], fields[1], source_name, line_number, 1, &interval.start_ns,
                                          &interval.end_ns);
        !s.ok()) {
      return s;
    }
    if (!ParseLabelKind(fields[2], &interval.kind)) {
      return CsvError(source_name, line_number, 3,
                      absl::StrFormat("kind '%s' is not fault, commanded_transient or nuisance", fields[2]));
    }
    if (const size_t at = FindControlCharacter(fields[3]); at != std::string_view::npos) {
      return CsvError(source_name, line_number, 4,
                      absl::StrFormat("name '%s' holds a control character (byte 0x%02X at offset %d); a label "
                                      "name is one line of printable text",
                                      QuoteForError(fields[3]), static_cast<unsigned char>(fields[3][at]), at));
    }
    interval.name = std::string(fields[3]);
    labels.push_back(std::move(interval));
  }
  return labels;
}

absl::StatusOr<Labels> ReadLabelsCsv(const std::string& path) {
  absl::StatusOr<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseLabelsCsv(*text, path);
}

absl::StatusOr<std::string> FormatLabelsCsv(const Labels& labels) {
  std::string text = "start_ns,end_ns,kind,name\n";
  for (size_t i = 0; i < labels.size(); ++i) {
    const LabelInterval& label = labels[i];
    LabelKind kind;
    if (!ParseLabelKind(LabelKindName(label.kind), &kind)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "labels[", i, "].kind: unknown value ", static_cast<int>(label.kind)));
    }
    if (label.end_ns < label.start_ns) {
      return absl::InvalidArgumentError(absl::StrCat("labels[", i, "]: end_ns ", label.end_ns,
                                                     " is before start_ns ", label.start_ns));
    }
    if (!IsWritableLabelName(label.name)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "labels[", i, "].name: '", QuoteForError(label.name),
          "' cannot be a labels cell (holds ',', a control character or edge spaces)"));
    }
    AppendCsvInt64(label.start_ns, &text);
    text.push_back(',');
    AppendCsvInt64(label.end_ns, &text);
    absl::StrAppendFormat(&text, ",%s,%s\n", LabelKindName(label.kind), label.name);
  }
  return text;
}

absl::Status WriteLabelsCsv(const Labels& labels, const std::string& path) {
  absl::StatusOr<std::string> text = FormatLabelsCsv(labels);
  if (!text.ok()) return text.status();
  return WriteTextFileAtomically(path, *text);
}

}  // namespace hotfire::formats
