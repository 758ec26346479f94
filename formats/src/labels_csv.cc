#include "hotfire/formats/labels_csv.h"

#include <array>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/formats/csv_text.h"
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

absl::Status WriteLabelsCsv(const Labels& labels, const std::string& path) {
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
    if (!IsWritableCsvCell(label.name)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "labels[", i, "].name: '", label.name,
          "' cannot be a CSV cell (holds ',', ';', a line break or edge spaces)"));
    }
    AppendCsvInt64(label.start_ns, &text);
    text.push_back(',');
    AppendCsvInt64(label.end_ns, &text);
    absl::StrAppendFormat(&text, ",%s,%s\n", LabelKindName(label.kind), label.name);
  }
  return WriteTextFileAtomically(path, text);
}

}  // namespace hotfire::formats
