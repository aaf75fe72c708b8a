#pragma once
// The built-in web monitor (obms/net/web/monitor.html), compiled into obms so
// that the page needs nothing but obms: no files to install, no CDN.

namespace obms {

/// The page's HTML, served on the Foxglove bridge's port at GET /.
extern const char* const kMonitorPage;

}  // namespace obms
