// The version and build of this Hotfire, for every program's --version and for ServerInfo.
//
// Values are fixed when CMake configures the build (project(VERSION), `git describe` of the source
// tree if it is a git checkout, the build type and the compiler); they never change at run time.
// Thread-safe: plain constants.
#ifndef HOTFIRE_VERSION_H_
#define HOTFIRE_VERSION_H_

#include <string>
#include <string_view>

namespace hotfire {

// "0.1.0": the release version (CMake's PROJECT_VERSION), semantic versioning.
std::string_view Version();

// What was built: "git 3b9050d, RelWithDebInfo, GNU 12.2.0"; "git unknown" outside a checkout.
std::string_view BuildDescription();

// The line every program prints for --version: "<program> 0.1.0 (git 3b9050d, RelWithDebInfo, GNU 12.2.0)".
std::string VersionLine(std::string_view program);

}  // namespace hotfire

#endif  // HOTFIRE_VERSION_H_
