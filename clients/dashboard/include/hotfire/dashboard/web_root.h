// Where hotfire-dashboard finds its page (index.html, app.js, style.css and uPlot's dist/) when
// --web_root is not given. An installed dashboard (cmake --install, the hotfire-dashboard Debian
// package, the container image) finds the page the install put beside it, at
// <prefix>/share/hotfire/dashboard for the program <prefix>/bin/hotfire-dashboard, whatever the
// prefix and wherever the tree was moved or extracted; a dashboard run from its build tree finds
// no such folder and uses the sources' web/ folder, compiled in. Pure functions of their
// arguments and the file system; thread-safe.
#ifndef HOTFIRE_DASHBOARD_WEB_ROOT_H_
#define HOTFIRE_DASHBOARD_WEB_ROOT_H_

#include <string>
#include <string_view>

namespace hotfire::dashboard {

// <dir>/../share/hotfire/dashboard for the program at <dir>/<name>, lexically normalised
// ("/usr/bin/hotfire-dashboard" gives "/usr/share/hotfire/dashboard"). Empty for an empty path.
std::string InstalledWebRoot(std::string_view executable);

// InstalledWebRoot(executable) when it holds an index.html; otherwise source_web_root (the build's
// compiled-in default). `executable` is the program's real path (/proc/self/exe), or empty when
// it could not be read.
std::string DefaultWebRoot(std::string_view executable, std::string_view source_web_root);

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_WEB_ROOT_H_
