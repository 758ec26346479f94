#include "hotfire/dashboard/web_root.h"

#include <filesystem>
#include <system_error>

namespace hotfire::dashboard {

std::string InstalledWebRoot(std::string_view executable) {
  if (executable.empty()) return "";
  const std::filesystem::path program(executable);
  return (program.parent_path() / ".." / "share" / "hotfire" / "dashboard").lexically_normal().string();
}

std::string DefaultWebRoot(std::string_view executable, std::string_view source_web_root) {
  const std::string installed = InstalledWebRoot(executable);
  std::error_code error;  // an unreadable folder is "not installed there", never an exception
  if (!installed.empty() && std::filesystem::is_regular_file(std::filesystem::path(installed) / "index.html", error)) {
    return installed;
  }
  return std::string(source_web_root);
}

}  // namespace hotfire::dashboard
