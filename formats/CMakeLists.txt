# hotfire::formats: files people and tools exchange: CSV recordings, labels, per-sample outputs,
# HDF5 recordings, and JSON run configurations read through protobuf's JSON mapping into
# hotfire::core structs.
hotfire_add_library(formats)
target_link_libraries(hotfire_formats
  PUBLIC hotfire::core hotfire::proto absl::status absl::statusor absl::strings
  PRIVATE absl::str_format PkgConfig::HOTFIRE_HDF5)
# OpenRecording (recording_reader.cc) reads ".h5"/".hdf5" through OpenHdf5Recording when defined.
target_compile_definitions(hotfire_formats PUBLIC HOTFIRE_HAVE_HDF5)
