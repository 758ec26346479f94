#include "hotfire/formats/recording_hdf5.h"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/string_view.h"
#include "hotfire/formats/csv_text.h"

namespace hotfire::formats {
namespace {

constexpr absl::string_view kTimeNs = "time_ns";
constexpr absl::string_view kTimeS = "time_s";
// The longest HDF5 message and list of names an error carries, bytes.
constexpr size_t kMaxMessageBytes = 300;
constexpr int kMaxListedNames = 20;

// An HDF5 identifier and the function that releases it; move-only.
class Handle {
 public:
  using Close = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Close close) : id_(id), close_(close) {}
  Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, -1)), close_(other.close_) {}
  Handle& operator=(Handle&& other) noexcept {
    std::swap(id_, other.id_);
    std::swap(close_, other.close_);
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  Close close_ = nullptr;
};

// HDF5 keeps its error stack per thread (thread-safe build), and prints it to stderr unless told
// not to, per thread too: every entry point calls this first.
void SilenceHdf5Errors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

// Below a missing filter ("required filter 'lzf' is not registered") HDF5 stacks its failed
// search for a plugin ("can't open directory: .../plugins"), which says less: skipped.
herr_t CollectInnermost(unsigned /*n*/, const H5E_error2_t* error, void* out) {
  if (error->desc != nullptr && error->desc[0] != '\0' && error->maj_num != H5E_PLUGIN) {
    *static_cast<std::string*>(out) = error->desc;
  }
  return 0;
}

// The innermost (most specific) message of the thread's HDF5 error stack, e.g. "truncated file:
// eof = 96, sblock->base_addr = 0, stored_eof = 2048"; clears the stack.
std::string TakeHdf5Error() {
  std::string message;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, CollectInnermost, &message);
  H5Eclear2(H5E_DEFAULT);
  if (message.empty()) return "HDF5 gave no reason";
  if (message.size() > kMaxMessageBytes) message = absl::StrCat(message.substr(0, kMaxMessageBytes), "...");
  return message;
}

// A channel or field name must be short and printable (UTF-8 is fine), as a CSV header's are.
absl::Status CheckName(const std::string& name, absl::string_view where) {
  if (name.size() > static_cast<size_t>(kMaxHdf5NameBytes)) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": name '", QuoteForError(name), "' is longer than ",
                                                   kMaxHdf5NameBytes, " bytes"));
  }
  for (const char c : name) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": name '", QuoteForError(name, kMaxHdf5NameBytes), "' holds a control character"));
    }
  }
  return absl::OkStatus();
}

std::string JoinPath(absl::string_view group, absl::string_view name) {
  return group == "/" ? absl::StrCat("/", name) : absl::StrCat(group, "/", name);
}

const char* ClassName(H5T_class_t type_class) {
  switch (type_class) {
    case H5T_INTEGER: return "an integer";
    case H5T_FLOAT: return "a float";
    case H5T_STRING: return "a string";
    case H5T_COMPOUND: return "a compound (table)";
    case H5T_ARRAY: return "an array";
    case H5T_ENUM: return "an enum";
    case H5T_VLEN: return "a variable-length sequence";
    case H5T_BITFIELD: return "a bitfield";
    case H5T_OPAQUE: return "an opaque";
    case H5T_REFERENCE: return "a reference";
    case H5T_TIME: return "a time";
    default: return "an unknown";
  }
}

enum class TimeKind { kNs, kSeconds };

// What a time column may be: time_ns any integer, time_s a float. Empty when `type_class` fits.
std::string TimeTypeProblem(TimeKind kind, H5T_class_t type_class) {
  if (kind == TimeKind::kNs && type_class != H5T_INTEGER) {
    return absl::StrCat("time_ns is ", ClassName(type_class),
                        " type; it must be an integer number of nanoseconds (a float time is time_s)");
  }
  if (kind == TimeKind::kSeconds && type_class != H5T_FLOAT) {
    return absl::StrCat("time_s is ", ClassName(type_class),
                        " type; it must be a float number of seconds (an integer time is time_ns)");
  }
  return "";
}

// Rows of one recording in its file, whatever the layout: fills rows [first, first + count) of
// every channel (block->columns, already sized) and the time, in ns (block->time_ns) or seconds.
class RowSource {
 public:
  virtual ~RowSource() = default;
  virtual absl::Status Read(int64_t first, int64_t count, hid_t transfer, SampleBlock* block,
                            std::vector<double>* seconds) = 0;
};

// The hyperslab [first, first + count) of a 1-D dataset's file space and a memory space of
// `count` elements.
struct Selection {
  Handle file_space;
  Handle memory_space;
};

absl::StatusOr<Selection> SelectRows(hid_t dataset, int64_t first, int64_t count) {
  Selection selection{Handle(H5Dget_space(dataset), H5Sclose), Handle()};
  const hsize_t start[1] = {static_cast<hsize_t>(first)};
  const hsize_t size[1] = {static_cast<hsize_t>(count)};
  if (!selection.file_space.ok() ||
      H5Sselect_hyperslab(selection.file_space.get(), H5S_SELECT_SET, start, nullptr, size, nullptr) < 0) {
    return absl::InternalError(TakeHdf5Error());
  }
  selection.memory_space = Handle(H5Screate_simple(1, size, nullptr), H5Sclose);
  if (!selection.memory_space.ok()) return absl::InternalError(TakeHdf5Error());
  return selection;
}

std::string RowsWhere(absl::string_view where, int64_t first, int64_t count) {
  return absl::StrCat(where, "[", first, "]: cannot read rows ", first, " to ", first + count - 1, ": ");
}

// Layout (a): one dataset per channel and one for the time.
class GroupRows : public RowSource {
 public:
  struct Column {
    Handle dataset;
    std::string where;  // "run.h5:/acq/p_in"
  };
  GroupRows(Column time, TimeKind kind, std::vector<Column> channels)
      : time_(std::move(time)), kind_(kind), channels_(std::move(channels)) {}

  absl::Status Read(int64_t first, int64_t count, hid_t transfer, SampleBlock* block,
                    std::vector<double>* seconds) override {
    void* time_out = kind_ == TimeKind::kNs ? static_cast<void*>(block->time_ns.data()) : seconds->data();
    const hid_t time_type = kind_ == TimeKind::kNs ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE;
    if (absl::Status s = ReadOne(time_, time_type, first, count, transfer, time_out); !s.ok()) return s;
    for (size_t c = 0; c < channels_.size(); ++c) {
      if (absl::Status s = ReadOne(channels_[c], H5T_NATIVE_DOUBLE, first, count, transfer,
                                   block->columns[c].data());
          !s.ok()) {
        return s;
      }
    }
    return absl::OkStatus();
  }

 private:
  static absl::Status ReadOne(const Column& column, hid_t memory_type, int64_t first, int64_t count,
                              hid_t transfer, void* out) {
    absl::StatusOr<Selection> rows = SelectRows(column.dataset.get(), first, count);
    if (rows.ok() && H5Dread(column.dataset.get(), memory_type, rows->memory_space.get(),
                             rows->file_space.get(), transfer, out) >= 0) {
      return absl::OkStatus();
    }
    const std::string reason = rows.ok() ? TakeHdf5Error() : std::string(rows.status().message());
    return absl::InvalidArgumentError(absl::StrCat(RowsWhere(column.where, first, count), reason));
  }

  Column time_;
  TimeKind kind_;
  std::vector<Column> channels_;
};

// Layout (b): one dataset of a compound type; HDF5 converts the fields we name, by name, into a
// row of int64 or double slots.
class TableRows : public RowSource {
 public:
  TableRows(Handle dataset, std::string where, Handle row_type, size_t width)
      : dataset_(std::move(dataset)), where_(std::move(where)), row_type_(std::move(row_type)), width_(width) {}

  // Slot 0 is the time, slot c + 1 channel c; each slot is 8 bytes.
  static absl::StatusOr<Handle> MakeRowType(absl::string_view time_name, TimeKind kind,
                                           const std::vector<std::string>& channels) {
    Handle type(H5Tcreate(H5T_COMPOUND, 8 * (channels.size() + 1)), H5Tclose);
    if (!type.ok() || H5Tinsert(type.get(), std::string(time_name).c_str(), 0,
                                kind == TimeKind::kNs ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE) < 0) {
      return absl::InternalError(TakeHdf5Error());
    }
    for (size_t c = 0; c < channels.size(); ++c) {
      if (H5Tinsert(type.get(), channels[c].c_str(), 8 * (c + 1), H5T_NATIVE_DOUBLE) < 0) {
        return absl::InternalError(TakeHdf5Error());
      }
    }
    return type;
  }

  absl::Status Read(int64_t first, int64_t count, hid_t transfer, SampleBlock* block,
                    std::vector<double>* seconds) override {
    buffer_.resize(static_cast<size_t>(count) * width_);
    absl::StatusOr<Selection> rows = SelectRows(dataset_.get(), first, count);
    if (!rows.ok() || H5Dread(dataset_.get(), row_type_.get(), rows->memory_space.get(),
                              rows->file_space.get(), transfer, buffer_.data()) < 0) {
      const std::string reason = rows.ok() ? TakeHdf5Error() : std::string(rows.status().message());
      return absl::InvalidArgumentError(absl::StrCat(RowsWhere(where_, first, count), reason));
    }
    for (size_t i = 0; i < static_cast<size_t>(count); ++i) {
      const uint64_t* row = buffer_.data() + i * width_;
      if (seconds == nullptr) {
        std::memcpy(&block->time_ns[i], &row[0], 8);
      } else {
        std::memcpy(&(*seconds)[i], &row[0], 8);
      }
      for (size_t c = 0; c + 1 < width_; ++c) std::memcpy(&block->columns[c][i], &row[c + 1], 8);
    }
    return absl::OkStatus();
  }

 private:
  Handle dataset_;
  std::string where_;
  Handle row_type_;
  size_t width_;                  // slots per row
  std::vector<uint64_t> buffer_;  // one block of rows, reused
};

// What opening found: the channels, the time column and how to read rows.
struct Layout {
  std::vector<std::string> channel_names;
  TimeKind time_kind = TimeKind::kNs;
  std::string time_where;  // "run.h5:/acq/time_ns" or "run.h5:/acq/table" for row errors
  std::string time_name;   // "time_ns" or "time_s"
  int64_t rows = 0;
  std::unique_ptr<RowSource> source;
};

// A 1-D dataset's length, or the error naming it.
absl::StatusOr<int64_t> RowsOf1D(hid_t dataset, absl::string_view where) {
  Handle space(H5Dget_space(dataset), H5Sclose);
  if (!space.ok()) return absl::InvalidArgumentError(absl::StrCat(where, ": ", TakeHdf5Error()));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank != 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, ": has ", rank, " dimensions; a channel or table must be a 1-D dataset (one value per sample)"));
  }
  hsize_t dims[1] = {0};
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  return static_cast<int64_t>(dims[0]);
}

// The group's member names in creation order when it tracks that, by name otherwise.
absl::StatusOr<std::vector<std::string>> MemberNames(hid_t group, absl::string_view where) {
  H5G_info_t info;
  if (H5Gget_info(group, &info) < 0) return absl::InvalidArgumentError(absl::StrCat(where, ": ", TakeHdf5Error()));
  if (info.nlinks > static_cast<hsize_t>(kMaxHdf5Members)) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": holds ", info.nlinks, " members, more than ",
                                                   kMaxHdf5Members, "; point at the group of the channels"));
  }
  H5_index_t order = H5_INDEX_NAME;
  Handle create_list(H5Gget_create_plist(group), H5Pclose);
  unsigned flags = 0;
  if (create_list.ok() && H5Pget_link_creation_order(create_list.get(), &flags) >= 0 &&
      (flags & H5P_CRT_ORDER_INDEXED) != 0) {
    order = H5_INDEX_CRT_ORDER;
  }
  std::vector<std::string> names;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t length = H5Lget_name_by_idx(group, ".", order, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (length < 0) return absl::InvalidArgumentError(absl::StrCat(where, ": ", TakeHdf5Error()));
    if (length > kMaxHdf5NameBytes) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": member ", i, "'s name is ", length,
                                                     " bytes, longer than ", kMaxHdf5NameBytes));
    }
    std::string name(static_cast<size_t>(length), '\0');
    if (H5Lget_name_by_idx(group, ".", order, H5_ITER_INC, i, name.data(), name.size() + 1, H5P_DEFAULT) < 0) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": ", TakeHdf5Error()));
    }
    names.push_back(std::move(name));
  }
  return names;
}

std::string ListNames(const std::vector<std::string>& names) {
  if (names.empty()) return "nothing";
  std::vector<std::string> shown;
  for (size_t i = 0; i < names.size() && i < static_cast<size_t>(kMaxListedNames); ++i) {
    shown.push_back(QuoteForError(names[i], kMaxHdf5NameBytes));
  }
  std::string list = absl::StrJoin(shown, ", ");
  if (names.size() > shown.size()) absl::StrAppend(&list, ", ... (", names.size(), " in all)");
  return list;
}

// The dataset `name` in `location` opened again, when it is chunked, with a chunk cache that
// holds a whole chunk. HDF5's default cache is 1 MiB a dataset: a bigger chunk would be read and
// decompressed again for every Read of fewer rows than a chunk (8 MB gzip chunks, 4096 rows a
// Read, as detect reads: 249 s instead of 1.6 s for 4 M samples). A chunk is at most
// kMaxHdf5ChunkBytes and the caches at most kMaxHdf5ChunkCacheBytes in all (`*cache_bytes`
// sums them), so the file does not decide how much memory reading it takes.
absl::StatusOr<Handle> OpenWithChunkCache(hid_t location, const std::string& name, const std::string& where,
                                          uint64_t* cache_bytes) {
  Handle dataset(H5Dopen2(location, name.c_str(), H5P_DEFAULT), H5Dclose);
  Handle create(dataset.ok() ? H5Dget_create_plist(dataset.get()) : -1, H5Pclose);
  Handle type(dataset.ok() ? H5Dget_type(dataset.get()) : -1, H5Tclose);
  if (!create.ok() || !type.ok()) return absl::InvalidArgumentError(absl::StrCat(where, ": ", TakeHdf5Error()));
  if (H5Pget_layout(create.get()) != H5D_CHUNKED) return dataset;
  hsize_t chunk[H5S_MAX_RANK] = {0};
  const int rank = H5Pget_chunk(create.get(), H5S_MAX_RANK, chunk);
  uint64_t bytes = H5Tget_size(type.get());
  for (int d = 0; d < rank; ++d) bytes *= chunk[d];
  if (bytes > static_cast<uint64_t>(kMaxHdf5ChunkBytes)) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, ": chunks of ", chunk[0], " rows (", bytes, " bytes), more than ", kMaxHdf5ChunkBytes / (1 << 20),
        " MiB; re-export it with smaller chunks (h5repack -l CHUNK=65536)"));
  }
  *cache_bytes += bytes;
  if (*cache_bytes > static_cast<uint64_t>(kMaxHdf5ChunkCacheBytes)) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, ": its chunks bring the chunk caches of this recording's datasets to ", *cache_bytes,
        " bytes, more than ", kMaxHdf5ChunkCacheBytes / (1 << 20), " MiB; re-export it with smaller chunks"));
  }
  constexpr uint64_t kDefaultCacheBytes = 1 << 20;
  if (bytes <= kDefaultCacheBytes) return dataset;
  Handle access(H5Pcreate(H5P_DATASET_ACCESS), H5Pclose);
  if (!access.ok() || H5Pset_chunk_cache(access.get(), H5D_CHUNK_CACHE_NSLOTS_DEFAULT, bytes,
                                         H5D_CHUNK_CACHE_W0_DEFAULT) < 0) {
    return absl::InternalError(absl::StrCat(where, ": ", TakeHdf5Error()));
  }
  // HDF5 shares one dataset object among the opens of a dataset, with the first open's cache:
  // every other handle on it must be closed before it is opened again with this one.
  dataset = Handle();
  dataset = Handle(H5Dopen2(location, name.c_str(), access.get()), H5Dclose);
  if (!dataset.ok()) return absl::InvalidArgumentError(absl::StrCat(where, ": ", TakeHdf5Error()));
  return dataset;
}

// Layout (a). `object` is the group's path ("/acq"), `where` "run.h5:/acq".
absl::StatusOr<Layout> OpenGroupLayout(hid_t group, const std::string& file, const std::string& object) {
  const std::string where = absl::StrCat(file, ":", object);
  absl::StatusOr<std::vector<std::string>> names = MemberNames(group, where);
  if (!names.ok()) return names.status();

  struct Found {
    std::string name;
    GroupRows::Column column;
    H5T_class_t type_class;
    int64_t rows;
  };
  std::vector<Found> datasets;
  std::vector<std::string> dataset_names;
  uint64_t cache_bytes = 0;
  for (const std::string& name : *names) {
    if (absl::Status s = CheckName(name, where); !s.ok()) return s;  // before `name` goes into messages
    const std::string member_where = absl::StrCat(file, ":", JoinPath(object, name));
    Handle member(H5Oopen(group, name.c_str(), H5P_DEFAULT), H5Oclose);
    if (!member.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(member_where, ": cannot open: ", TakeHdf5Error()));
    }
    if (H5Iget_type(member.get()) != H5I_DATASET) continue;  // subgroups, named types: not channels
    Handle type(H5Dget_type(member.get()), H5Tclose);
    const H5T_class_t type_class = type.ok() ? H5Tget_class(type.get()) : H5T_NO_CLASS;
    absl::StatusOr<int64_t> rows = RowsOf1D(member.get(), member_where);
    if (!rows.ok()) return rows.status();
    member = Handle();  // closed before OpenWithChunkCache opens it again
    absl::StatusOr<Handle> dataset = OpenWithChunkCache(group, name, member_where, &cache_bytes);
    if (!dataset.ok()) return dataset.status();
    dataset_names.push_back(name);
    datasets.push_back({name, {std::move(*dataset), member_where}, type_class, *rows});
  }

  const auto find = [&](absl::string_view name) {
    return std::find_if(datasets.begin(), datasets.end(), [&](const Found& f) { return f.name == name; });
  };
  const auto ns = find(kTimeNs);
  const auto s = find(kTimeS);
  if (ns != datasets.end() && s != datasets.end()) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": holds both time_ns and time_s; keep one time dataset"));
  }
  if (ns == datasets.end() && s == datasets.end()) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, ": no time dataset: expected time_ns (integer nanoseconds) or time_s (float seconds); the group ",
        "holds ", dataset_names.empty() ? "no datasets" : absl::StrCat("datasets ", ListNames(dataset_names)),
        names->size() > dataset_names.size() ? (dataset_names.empty() ? ", only subgroups" : " and subgroups") : "",
        " (a table is read by pointing at it: file.h5:/path/to/table)"));
  }
  Layout layout;
  const auto time = ns != datasets.end() ? ns : s;
  layout.time_kind = ns != datasets.end() ? TimeKind::kNs : TimeKind::kSeconds;
  layout.time_name = time->name;
  layout.time_where = time->column.where;
  layout.rows = time->rows;
  if (const std::string problem = TimeTypeProblem(layout.time_kind, time->type_class); !problem.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(time->column.where, ": ", problem));
  }
  if (datasets.size() - 1 > static_cast<size_t>(kMaxHdf5Channels)) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": ", datasets.size() - 1, " channels, more than ",
                                                   kMaxHdf5Channels));
  }
  std::vector<GroupRows::Column> channels;
  for (Found& found : datasets) {
    if (found.name == layout.time_name) continue;
    if (found.type_class != H5T_INTEGER && found.type_class != H5T_FLOAT) {
      return absl::InvalidArgumentError(absl::StrCat(found.column.where, ": is ", ClassName(found.type_class),
                                                     " dataset; a channel must be integer or float"));
    }
    if (found.rows != layout.rows) {
      return absl::InvalidArgumentError(absl::StrCat(found.column.where, ": has ", found.rows, " rows, ",
                                                     JoinPath(object, layout.time_name), " has ", layout.rows));
    }
    layout.channel_names.push_back(found.name);
    channels.push_back(std::move(found.column));
  }
  GroupRows::Column time_column = std::move(time->column);
  layout.source = std::make_unique<GroupRows>(std::move(time_column), layout.time_kind, std::move(channels));
  return layout;
}

// Layout (b): the dataset `object` ("/acq/table") of `file`, `where` "run.h5:/acq/table".
absl::StatusOr<Layout> OpenTableLayout(hid_t file, const std::string& object, const std::string& where) {
  Handle dataset(H5Dopen2(file, object.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dataset.ok()) return absl::InvalidArgumentError(absl::StrCat(where, ": ", TakeHdf5Error()));
  Handle type(H5Dget_type(dataset.get()), H5Tclose);
  if (!type.ok()) return absl::InvalidArgumentError(absl::StrCat(where, ": ", TakeHdf5Error()));
  const H5T_class_t type_class = H5Tget_class(type.get());
  if (type_class != H5T_COMPOUND) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, ": is a dataset of ", ClassName(type_class),
        " type; a recording is a group of channel datasets or a table (a dataset of a compound type)"));
  }
  absl::StatusOr<int64_t> rows = RowsOf1D(dataset.get(), where);
  if (!rows.ok()) return rows.status();
  uint64_t cache_bytes = 0;
  dataset = Handle();  // closed before OpenWithChunkCache opens it again
  absl::StatusOr<Handle> cached = OpenWithChunkCache(file, object, where, &cache_bytes);
  if (!cached.ok()) return cached.status();
  dataset = std::move(*cached);
  const int fields = H5Tget_nmembers(type.get());
  if (fields > kMaxHdf5Channels + 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": ", fields, " fields, more than ", kMaxHdf5Channels, " channels and a time"));
  }
  Layout layout;
  layout.rows = *rows;
  layout.time_where = where;
  std::vector<std::string> field_names;
  for (int f = 0; f < fields; ++f) {
    char* raw = H5Tget_member_name(type.get(), static_cast<unsigned>(f));
    if (raw == nullptr) return absl::InvalidArgumentError(absl::StrCat(where, ": ", TakeHdf5Error()));
    std::string name(raw);
    H5free_memory(raw);
    const std::string field_where = absl::StrCat(where, " field ", f);
    if (absl::Status s = CheckName(name, field_where); !s.ok()) return s;
    field_names.push_back(name);
    const H5T_class_t field_class = H5Tget_member_class(type.get(), static_cast<unsigned>(f));
    if (name == kTimeNs || name == kTimeS) {
      if (!layout.time_name.empty()) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": has fields ", layout.time_name, " and ", name,
                                                       "; keep one time field"));
      }
      layout.time_name = name;
      layout.time_kind = name == kTimeNs ? TimeKind::kNs : TimeKind::kSeconds;
      if (const std::string problem = TimeTypeProblem(layout.time_kind, field_class); !problem.empty()) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": field ", problem));
      }
      continue;
    }
    if (field_class != H5T_INTEGER && field_class != H5T_FLOAT) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": field '", QuoteForError(name, kMaxHdf5NameBytes), "' is ",
                                                     ClassName(field_class), "; a channel must be integer or float"));
    }
    layout.channel_names.push_back(name);
  }
  if (layout.time_name.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, ": no time field: expected time_ns (integer nanoseconds) or time_s (float seconds); the table has ",
        fields == 0 ? "no fields" : absl::StrCat("fields ", ListNames(field_names))));
  }
  absl::StatusOr<Handle> row_type = TableRows::MakeRowType(layout.time_name, layout.time_kind, layout.channel_names);
  if (!row_type.ok()) return absl::InvalidArgumentError(absl::StrCat(where, ": ", row_type.status().message()));
  layout.source = std::make_unique<TableRows>(std::move(dataset), where, std::move(*row_type),
                                              layout.channel_names.size() + 1);
  return layout;
}

// A value that does not fit the type it is read into (an unsigned time_ns past 2^63 - 1, a long
// double past DBL_MAX) fails the read rather than being clipped.
H5T_conv_ret_t AbortOnRangeError(H5T_conv_except_t kind, hid_t, hid_t, void*, void*, void*) {
  if (kind == H5T_CONV_EXCEPT_RANGE_HI || kind == H5T_CONV_EXCEPT_RANGE_LOW) return H5T_CONV_ABORT;
  return H5T_CONV_UNHANDLED;
}

// Seconds -> ns, rounded to the nearest, as the CSV reader does for a time_s it cannot read exactly.
bool SecondsToNs(double seconds, int64_t* ns) {
  if (!std::isfinite(seconds)) return false;
  const double scaled = std::round(seconds * 1e9);
  if (!(std::abs(scaled) < 9.2e18)) return false;
  *ns = static_cast<int64_t>(scaled);
  return true;
}

class Hdf5RecordingReader : public RecordingReader {
 public:
  Hdf5RecordingReader(std::string source_name, Handle file, Handle transfer, Layout layout)
      : source_name_(std::move(source_name)),
        file_(std::move(file)),
        transfer_(std::move(transfer)),
        layout_(std::move(layout)) {}

  const std::vector<std::string>& channel_names() const override { return layout_.channel_names; }
  const std::string& source_name() const override { return source_name_; }
  std::vector<std::string> TakeWarnings() override { return {}; }

  absl::StatusOr<int64_t> Read(int64_t max_rows, SampleBlock* block) override {
    if (!status_.ok()) return status_;
    if (max_rows < 1) {
      return absl::InvalidArgumentError(absl::StrCat(source_name_, ": Read of ", max_rows, " rows; it must be >= 1"));
    }
    SilenceHdf5Errors();
    const int64_t count = std::min(max_rows, layout_.rows - next_row_);
    block->time_ns.resize(static_cast<size_t>(count));
    block->columns.resize(layout_.channel_names.size());
    for (std::vector<double>& column : block->columns) column.resize(static_cast<size_t>(count));
    if (count == 0) return 0;
    const bool in_seconds = layout_.time_kind == TimeKind::kSeconds;
    if (in_seconds) seconds_.resize(static_cast<size_t>(count));
    status_ = layout_.source->Read(next_row_, count, transfer_.get(), block, in_seconds ? &seconds_ : nullptr);
    if (status_.ok()) status_ = CheckTimes(count, block);
    if (!status_.ok()) {
      block->Clear();
      return status_;
    }
    next_row_ += count;
    return count;
  }

 private:
  // Converts time_s to ns and checks that time increases strictly, from the previous block on.
  absl::Status CheckTimes(int64_t count, SampleBlock* block) {
    for (int64_t i = 0; i < count; ++i) {
      const int64_t row = next_row_ + i;
      int64_t& t = block->time_ns[static_cast<size_t>(i)];
      std::string shown = absl::StrCat(layout_.time_name, " ", t);
      if (layout_.time_kind == TimeKind::kSeconds) {
        const double seconds = seconds_[static_cast<size_t>(i)];
        std::string seconds_text;  // shortest round trip: 1.0000000001, not StrCat's 1
        AppendCsvDouble(seconds, &seconds_text);
        if (!SecondsToNs(seconds, &t)) {
          return absl::InvalidArgumentError(absl::StrCat(layout_.time_where, "[", row, "]: time_s ", seconds_text,
                                                         " is not a time (finite, within +-292 years of 0)"));
        }
        shown = absl::StrCat("time_s ", seconds_text, " (", t, " ns)");
      }
      if (row > 0 && t <= last_time_ns_) {
        return absl::InvalidArgumentError(absl::StrCat(layout_.time_where, "[", row, "]: ", shown,
                                                       " is not after the previous sample's (", last_time_ns_,
                                                       " ns, row ", row - 1, ")"));
      }
      last_time_ns_ = t;
    }
    return absl::OkStatus();
  }

  std::string source_name_;
  Handle file_;  // declared first: closed after every object in it
  Handle transfer_;
  Layout layout_;
  int64_t next_row_ = 0;
  int64_t last_time_ns_ = 0;
  std::vector<double> seconds_;  // time_s of the block being read
  absl::Status status_;
};

bool EndsWithHdf5Extension(absl::string_view file) {
  return absl::EndsWithIgnoreCase(file, ".h5") || absl::EndsWithIgnoreCase(file, ".hdf5");
}

// The object's parent group's members, for "no such object" (empty when the parent is missing).
std::string ParentListing(hid_t file, const std::string& object) {
  const size_t slash = object.find_last_of('/');
  const std::string parent = slash == 0 ? "/" : object.substr(0, slash);
  Handle group(H5Gopen2(file, parent.c_str(), H5P_DEFAULT), H5Gclose);
  if (!group.ok()) {
    H5Eclear2(H5E_DEFAULT);
    return "";
  }
  absl::StatusOr<std::vector<std::string>> names = MemberNames(group.get(), parent);
  if (!names.ok()) return "";
  return absl::StrCat("; ", parent, " holds ", ListNames(*names));
}

// Whether every link on the way to `object` ("/acq/run1") exists: H5Oopen of a missing path
// would say only "component not found".
bool ObjectExists(hid_t file, const std::string& object) {
  for (size_t slash = object.find('/', 1); ; slash = object.find('/', slash + 1)) {
    const std::string prefix = object.substr(0, slash);
    if (prefix != "/" && H5Lexists(file, prefix.c_str(), H5P_DEFAULT) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      return false;
    }
    if (slash == std::string::npos) return true;
  }
}

}  // namespace

Hdf5Location SplitHdf5Path(std::string_view std_path) {
  const absl::string_view path(std_path.data(), std_path.size());
  const std::string lower = absl::AsciiStrToLower(path);
  size_t cut = std::string::npos;
  for (const std::string_view marker : {std::string_view(".h5:/"), std::string_view(".hdf5:/")}) {
    const size_t at = lower.find(marker);
    if (at != std::string::npos && (cut == std::string::npos || at + marker.size() - 2 < cut)) {
      cut = at + marker.size() - 2;  // the ':'
    }
  }
  if (cut == std::string::npos) return {std::string(path), "/"};
  std::string object(path.substr(cut + 1));
  while (object.size() > 1 && object.back() == '/') object.pop_back();
  return {std::string(path.substr(0, cut)), object};
}

bool IsHdf5Path(std::string_view path) { return EndsWithHdf5Extension(SplitHdf5Path(path).file); }

absl::StatusOr<std::unique_ptr<RecordingReader>> OpenHdf5Recording(const std::string& path,
                                                                   const RecordingOptions& /*options*/) {
  SilenceHdf5Errors();
  const Hdf5Location location = SplitHdf5Path(path);
  std::error_code error;
  if (!std::filesystem::is_regular_file(location.file, error)) {
    return absl::NotFoundError(absl::StrCat(
        location.file, ": cannot open: ", error ? error.message() : "not a regular file",
        location.object == "/" ? "" : absl::StrCat(" (reading ", location.object, " in it)")));
  }
  if (H5Fis_hdf5(location.file.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return absl::InvalidArgumentError(
        absl::StrCat(location.file, ": not an HDF5 file (no HDF5 signature); CSV recordings end in .csv"));
  }
  Handle file(H5Fopen(location.file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(location.file, ": cannot open as HDF5: ", TakeHdf5Error()));
  }
  const std::string where = absl::StrCat(location.file, ":", location.object);
  if (!ObjectExists(file.get(), location.object)) {
    return absl::NotFoundError(absl::StrCat(where, ": no such group or dataset",
                                            ParentListing(file.get(), location.object)));
  }
  Handle object(H5Oopen(file.get(), location.object.c_str(), H5P_DEFAULT), H5Oclose);
  if (!object.ok()) {
    return absl::NotFoundError(absl::StrCat(where, ": cannot open: ", TakeHdf5Error(),
                                            ParentListing(file.get(), location.object)));
  }
  absl::StatusOr<Layout> layout;
  switch (H5Iget_type(object.get())) {
    case H5I_GROUP: layout = OpenGroupLayout(object.get(), location.file, location.object); break;
    case H5I_DATASET:
      object = Handle();  // OpenTableLayout opens it with its own chunk cache
      layout = OpenTableLayout(file.get(), location.object, where);
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": is neither a group nor a dataset (a named datatype?)"));
  }
  if (!layout.ok()) return layout.status();
  Handle transfer(H5Pcreate(H5P_DATASET_XFER), H5Pclose);
  if (!transfer.ok() || H5Pset_type_conv_cb(transfer.get(), AbortOnRangeError, nullptr) < 0) {
    return absl::InternalError(absl::StrCat(where, ": ", TakeHdf5Error()));
  }
  return std::make_unique<Hdf5RecordingReader>(path, std::move(file), std::move(transfer),
                                               std::move(*layout));
}

}  // namespace hotfire::formats
