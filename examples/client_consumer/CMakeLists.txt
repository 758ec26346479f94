# An outside project using the installed Hotfire client (docs/client.md, "The library from
# another project"). Build it against an install prefix P:
#
#   cmake --install build --prefix P --component client-dev
#   cmake -S examples/client_consumer -B consumer-build -DCMAKE_PREFIX_PATH=P
#   cmake --build consumer-build
#
# Nothing here refers to Hotfire's source tree: the package brings the headers, the libraries
# and what they link (Abseil, Eigen, protobuf, gRPC, found again by HotfireConfig.cmake).
cmake_minimum_required(VERSION 3.25)
project(hotfire_client_consumer LANGUAGES CXX)

find_package(Hotfire 0.1 REQUIRED COMPONENTS client)

add_executable(client_consumer main.cc)
target_link_libraries(client_consumer PRIVATE Hotfire::client)
