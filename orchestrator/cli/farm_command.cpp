#include "orchestrator/cli/farm_command.h"

#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "orchestrator/dds/farm.h"
#include "plant/common/error.h"

namespace phevsim {
namespace {

const char* farm_usage() {
  return "usage: phevsim farm FARM.pbtxt [options]\n"
         "\n"
         "Expands the farm file (a base scenario and sweeps, idl/farm.proto) and runs every\n"
         "scenario on workers: by default on local workers started for the farm, else on\n"
         "`phevsim worker` processes found on DDS. Writes one folder per scenario\n"
         "(scenario.pbtxt, trace.csv, summary.json) and the farm table NAME.csv in the\n"
         "output folder, rewritten after each scenario so that a crash loses nothing.\n"
         "\n"
         "options:\n"
         "  --dry-run       list the expanded scenarios; run nothing\n"
         "  --out DIR       output folder (default: the farm's output_directory)\n"
         "  --resume        keep the finished scenarios of an earlier run; run the rest\n"
         "  --fresh         start again even if the output folder holds a farm table\n"
         "  --workers N     local workers to start (default 2; 0: only workers on DDS)\n"
         "  --lanes N       scenarios per local worker at once (default: shared out, <= 256)\n"
         "  --wait-workers N  before the first scenario, wait (up to 60 s) for N workers\n"
         "                  (default: the local ones, else 1)\n"
         "  --no-files      only the farm table (no traces, no summaries)\n"
         "  --domain N      DDS domain id (default: $PHEVSIM_DDS_DOMAIN, else 0)\n"
         "  --group NAME    DDS partition (default: one of this farm alone; with --workers 0\n"
         "                  the default partition, where `phevsim worker` serves)\n"
         "  --quiet         no progress bar, no final lines\n"
         "  -h, --help      this text\n"
         "\n"
         "exit status: 0 all done, 3 some scenario failed (see the table), 2 bad input,\n"
         "4 the farm could not run (no worker, logger lost, interrupted)\n";
}

}  // namespace

int farm_command(const std::vector<std::string>& args) {
  FarmRequest request;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw Error(ErrorCode::kConfig, "farm: " + a + " needs a value");
      return args[++i];
    };
    auto count = [&](long lo, long hi) {
      const std::string& v = value();
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || n < lo || n > hi) {
        throw Error(ErrorCode::kConfig, "farm: " + a + " '" + v + "': an integer in " + std::to_string(lo) + ".." +
                                            std::to_string(hi) + " is allowed");
      }
      return static_cast<int>(n);
    };
    if (a == "-h" || a == "--help") {
      std::cout << farm_usage();
      return 0;
    } else if (a == "--dry-run") {
      request.dry_run = true;
    } else if (a == "--resume") {
      request.resume = true;
    } else if (a == "--fresh") {
      request.fresh = true;
    } else if (a == "--quiet") {
      request.quiet = true;
    } else if (a == "--no-files") {
      request.write_files = false;
    } else if (a == "--out") {
      request.out_dir = value();
    } else if (a == "--domain") {
      request.domain = value();
    } else if (a == "--group") {
      request.group = value();
    } else if (a == "--workers") {
      request.workers = count(0, 64);
    } else if (a == "--wait-workers") {
      request.wait_workers = count(1, 1024);
    } else if (a == "--lanes") {
      request.lanes = count(1, kMaxLanes);
    } else if (!a.empty() && a[0] == '-') {
      throw Error(ErrorCode::kConfig, "farm: unknown option '" + a + "'\n" + farm_usage());
    } else if (request.farm_path.empty()) {
      request.farm_path = a;
    } else {
      throw Error(ErrorCode::kConfig, "farm: one farm file expected, got also '" + a + "'");
    }
  }
  if (request.farm_path.empty()) throw Error(ErrorCode::kConfig, std::string("farm: no farm file\n") + farm_usage());
  if (request.resume && request.fresh) throw Error(ErrorCode::kConfig, "farm: --resume and --fresh exclude each other");
  const FarmOutcome outcome = run_farm_request(request);
  if (request.dry_run) return 0;
  if (!request.quiet) {
    const double rate = outcome.stepping_s > 0 ? static_cast<double>(outcome.steps) / outcome.stepping_s : 0;
    std::printf("farm: %zu done, %zu failed, %zu kept from before; %llu scenario-steps in %.2f s of stepping "
                "(%.0f scenario-steps/s), %.2f s in all\n",
                outcome.done, outcome.failed, outcome.skipped, static_cast<unsigned long long>(outcome.steps),
                outcome.stepping_s, rate, outcome.wall_s);
    std::printf("table: %s\n", outcome.table_path.c_str());
  }
  return outcome.failed > 0 ? 3 : 0;
}

}  // namespace phevsim
