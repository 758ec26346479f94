#include "hotfire/dashboard/web_root.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "gtest/gtest.h"

namespace hotfire::dashboard {
namespace {

namespace fs = std::filesystem;

// A fresh folder under TMPDIR, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    const char* base = std::getenv("TMPDIR");
    std::string pattern = std::string(base != nullptr && *base != '\0' ? base : "/tmp") + "/web_root_test.XXXXXX";
    path_ = mkdtemp(pattern.data()) != nullptr ? pattern : "";
  }
  ~TempDir() {
    std::error_code ignored;
    if (!path_.empty()) fs::remove_all(path_, ignored);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(WebRootTest, InstalledWebRootIsShareHotfireDashboardBesideTheProgramsBin) {
  EXPECT_EQ(InstalledWebRoot("/usr/bin/hotfire-dashboard"), "/usr/share/hotfire/dashboard");
  EXPECT_EQ(InstalledWebRoot("/opt/hotfire/bin/hotfire-dashboard"), "/opt/hotfire/share/hotfire/dashboard");
  EXPECT_EQ(InstalledWebRoot("/tmp/root/usr/bin/../bin/hotfire-dashboard"), "/tmp/root/usr/share/hotfire/dashboard");
  EXPECT_EQ(InstalledWebRoot(""), "");
}

TEST(WebRootTest, DefaultIsTheInstalledPageWhenItHoldsAnIndexHtml) {
  TempDir tmp;
  ASSERT_FALSE(tmp.path().empty());
  fs::create_directories(tmp.path() + "/usr/bin");
  fs::create_directories(tmp.path() + "/usr/share/hotfire/dashboard");
  std::ofstream(tmp.path() + "/usr/share/hotfire/dashboard/index.html") << "<!doctype html>\n";
  EXPECT_EQ(DefaultWebRoot(tmp.path() + "/usr/bin/hotfire-dashboard", "/src/clients/dashboard/web"),
            tmp.path() + "/usr/share/hotfire/dashboard");
}

TEST(WebRootTest, DefaultIsTheSourcesWebFolderWhenNothingIsInstalledBesideTheProgram) {
  TempDir tmp;
  ASSERT_FALSE(tmp.path().empty());
  // A build tree: the program in build/clients/dashboard/, no share/ folder beside it.
  fs::create_directories(tmp.path() + "/build/clients/dashboard");
  EXPECT_EQ(DefaultWebRoot(tmp.path() + "/build/clients/dashboard/hotfire-dashboard", "/src/web"), "/src/web");
  // A share/hotfire/dashboard folder without index.html (a half-removed install) is not the page.
  fs::create_directories(tmp.path() + "/build/clients/share/hotfire/dashboard");
  EXPECT_EQ(DefaultWebRoot(tmp.path() + "/build/clients/dashboard/hotfire-dashboard", "/src/web"), "/src/web");
  // No executable path (/proc/self/exe unreadable): the compiled-in folder.
  EXPECT_EQ(DefaultWebRoot("", "/src/web"), "/src/web");
}

}  // namespace
}  // namespace hotfire::dashboard
