// `phevsim dashboard`: the live view in a browser (docs/user-guide.md, "Dashboard"). An
// HTTP + WebSocket server (http_server.h) that watches the domain as `phevsim monitor`
// does (services/watch.h: the low-rate monitoring topics, every partition, never a
// peer anybody waits for) and serves one page, bundled into the binary with uPlot
// (web/, embedded at build time): the runs and farms seen, each scenario's time series,
// farm progress, and finished output folders overlaid with their summaries side by side
// (results_view.h).
#pragma once

#include <string>
#include <vector>

namespace phevsim::dashboard {

// Serves until SIGINT / SIGTERM (or --duration); returns the exit status. Throws
// Error(kConfig) for a bad option (--port, --bind, --root) or an address it cannot
// listen on.
int dashboard_command(const std::vector<std::string>& args);
std::string dashboard_usage();

}  // namespace phevsim::dashboard
