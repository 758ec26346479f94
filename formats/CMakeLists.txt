# hotfire::formats: files people and tools exchange: CSV recordings, labels, per-sample outputs,
# HDF5 recordings, and JSON run configurations read through protobuf's JSON mapping into
# hotfire::core structs.
hotfire_add_library(formats)
# libhdf5 --as-needed (HOTFIRE_AS_NEEDED, cmake/HotfireHdf5.cmake): only a program that reads
# recordings (the CLI) records it as NEEDED; hotfired and the dashboard link hotfire::formats
# for configurations and outputs and would otherwise load libhdf5 and through it libcurl, GnuTLS,
# Kerberos and LDAP, and depend on their packages.
target_link_libraries(hotfire_formats
  PUBLIC hotfire::core hotfire::proto absl::status absl::statusor absl::strings absl::time
  PRIVATE absl::str_format "$<LINK_LIBRARY:HOTFIRE_AS_NEEDED,hotfire::hdf5>")
