#include "orchestrator/cli/run_command.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/dds/dds_run.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"
#include "orchestrator/core/trace_writer.h"
#include "plant/common/data_root.h"
#include "plant/common/error.h"

namespace phevsim {
const char* run_usage() {
  return "usage: phevsim run SCENARIO.pbtxt [options]\n"
         "\n"
         "Runs one scenario and writes trace.csv (one row per step, units in the column\n"
         "names) and summary.json into the output folder, then prints the summary table.\n"
         "Nothing is written unless the run completes. By default the run goes over DDS:\n"
         "the plant, controller and logger services are started as child processes on\n"
         "this host (shared memory and UDP on 127.0.0.1 only) and stopped at the end.\n"
         "\n"
         "options:\n"
         "  --out DIR       output folder (default: the scenario's output.directory, else ./out)\n"
         "  --in-process    run plant and controller in this process, without DDS\n"
         "  --attach        use plant, controller and logger services already running\n"
         "                  (`phevsim plant`, `phevsim controller`, `phevsim logger`)\n"
         "  --domain N      DDS domain id (default: $PHEVSIM_DDS_DOMAIN, else 0)\n"
         "  --group NAME    DDS partition of the services (default: a private one when the\n"
         "                  services are started by the run, none with --attach)\n"
         "  --no-files      print the summary only; write nothing\n"
         "  --quiet         no progress bar, no table (files are still written)\n"
         "  -h, --help      this text\n"
         "\n"
         "exit status: 0 done, 2 bad configuration or input, 3 cannot write output, 4 run failed\n";
}

int run_command(const std::vector<std::string>& args) {
  RunRequest request;
  request.in_process = false;  // the command line runs over DDS unless told otherwise
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::cout << run_usage();
      return 0;
    } else if (a == "--out") {
      if (i + 1 >= args.size()) throw Error(ErrorCode::kConfig, "run: --out needs a folder");
      request.out_dir = args[++i];
    } else if (a == "--in-process") {
      request.in_process = true;
    } else if (a == "--attach") {
      request.attach = true;
    } else if (a == "--domain" || a == "--group") {
      if (i + 1 >= args.size()) throw Error(ErrorCode::kConfig, "run: " + a + " needs a value");
      (a == "--domain" ? request.domain : request.group) = args[++i];
    } else if (a == "--no-files") {
      request.write_files = false;
    } else if (a == "--quiet") {
      request.quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      throw Error(ErrorCode::kConfig, "run: unknown option '" + a + "'\n" + run_usage());
    } else if (request.scenario_path.empty()) {
      request.scenario_path = a;
    } else {
      throw Error(ErrorCode::kConfig, "run: one scenario file expected, got also '" + a + "'");
    }
  }
  if (request.scenario_path.empty()) throw Error(ErrorCode::kConfig, std::string("run: no scenario file\n") + run_usage());
  if (request.in_process && request.attach) throw Error(ErrorCode::kConfig, "run: --in-process and --attach exclude each other");
  const results::RunSummary s = run_scenario(request);
  if (!request.quiet) std::cout << summary_table(s);
  return 0;
}

}  // namespace phevsim
