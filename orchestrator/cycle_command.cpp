#include "orchestrator/cycle_command.h"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "plant/drive_cycle.h"
#include "plant/error.h"

namespace phevsim {
namespace {

constexpr double kMetresPerKm = 1000.0;
const char* const kColumnGap = "  ";

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, pattern, value);
  return buffer;
}

// A library name, or a CSV file when the argument looks like a path: it contains a
// '/' or ends in ".csv". A bare word is never looked up in the working folder, so a
// stray file cannot shadow a library cycle.
DriveCycle resolve_cycle(const std::string& name_or_file) {
  const std::string extension = ".csv";
  const bool is_path =
      name_or_file.find('/') != std::string::npos ||
      (name_or_file.size() > extension.size() &&
       name_or_file.compare(name_or_file.size() - extension.size(), extension.size(), extension) == 0);
  return is_path ? load_cycle_csv(name_or_file) : library_cycle(name_or_file);
}

// Rows of cells printed with each column padded to its widest cell: the first column
// left-aligned (names), the others right-aligned (numbers).
void print_aligned(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> widths;
  for (const auto& row : rows) {
    widths.resize(std::max(widths.size(), row.size()), 0);
    for (size_t j = 0; j < row.size(); ++j) widths[j] = std::max(widths[j], row[j].size());
  }
  for (const auto& row : rows) {
    std::string line;
    for (size_t j = 0; j < row.size(); ++j) {
      const std::string padding(widths[j] - row[j].size(), ' ');
      if (j > 0) line += kColumnGap;
      line += j == 0 ? row[j] + (j + 1 < row.size() ? padding : "") : padding + row[j];
    }
    std::cout << line << '\n';
  }
}

int run_list() {
  std::vector<std::vector<std::string>> rows;
  for (const auto& name : library_cycle_names()) {
    const CycleStats stats = cycle_stats(library_cycle(name));
    rows.push_back({name, format("%.0f s", stats.total_time_s), format("%.3f km", stats.distance_m / kMetresPerKm)});
  }
  print_aligned(rows);
  return 0;
}

int run_stats(const std::vector<std::string>& args) {
  bool csv = false;
  std::vector<std::string> cycles;
  for (size_t i = 1; i < args.size(); ++i) {
    if (args[i] == "--csv") {
      csv = true;
    } else if (args[i].size() > 1 && args[i][0] == '-') {
      throw Error(ErrorCode::kInput, "cycle stats: unknown option '" + args[i] +
                                         "' (allowed: --csv); see 'phevsim cycle --help'");
    } else {
      cycles.push_back(args[i]);
    }
  }
  if (cycles.empty()) {
    throw Error(ErrorCode::kInput,
                "cycle stats: no cycle given; name library cycles ('phevsim cycle list') or CSV files");
  }
  // Load everything first: a bad name fails before anything is printed.
  std::vector<std::pair<std::string, CycleStats>> results;
  for (const auto& c : cycles) {
    const DriveCycle cycle = resolve_cycle(c);
    results.emplace_back(cycle.name, cycle_stats(cycle));
  }

  if (csv) {
    std::cout << "cycle,distance_km,total_time_s,driving_time_s,stop_time_s,average_speed_kmh,"
                 "average_driving_speed_kmh,max_speed_kmh,stops,elevation_gain_m,elevation_loss_m\n";
    for (const auto& [name, s] : results) {
      std::cout << name << format(",%.4f", s.distance_m / kMetresPerKm) << format(",%.3f", s.total_time_s)
                << format(",%.3f", s.driving_time_s) << format(",%.3f", s.stop_time_s)
                << format(",%.4f", s.average_speed_kmh) << format(",%.4f", s.average_driving_speed_kmh)
                << format(",%.4f", s.max_speed_kmh) << ',' << s.stops << format(",%.3f", s.elevation_gain_m)
                << format(",%.3f", s.elevation_loss_m) << '\n';
    }
    return 0;
  }
  std::vector<std::vector<std::string>> rows = {
      {"cycle", "distance km", "total time s", "driving time s", "stop time s", "average speed km/h",
       "average driving speed km/h", "max speed km/h", "stops", "elevation gain m", "elevation loss m"}};
  for (const auto& [name, s] : results) {
    rows.push_back({name, format("%.3f", s.distance_m / kMetresPerKm), format("%.1f", s.total_time_s),
                    format("%.1f", s.driving_time_s), format("%.1f", s.stop_time_s),
                    format("%.2f", s.average_speed_kmh), format("%.2f", s.average_driving_speed_kmh),
                    format("%.1f", s.max_speed_kmh), std::to_string(s.stops), format("%.1f", s.elevation_gain_m),
                    format("%.1f", s.elevation_loss_m)});
  }
  print_aligned(rows);
  return 0;
}

}  // namespace

std::string cycle_command_usage() {
  return "Usage: phevsim cycle list\n"
         "       phevsim cycle stats [--csv] CYCLE...\n"
         "       phevsim cycle --help\n"
         "\n"
         "Drive cycles: the shipped library and your own CSV files.\n"
         "\n"
         "Commands:\n"
         "  list              the library cycles, one per line: name, duration (s), distance (km)\n"
         "  stats CYCLE...    statistics of each CYCLE (paper Table 2) as an aligned table:\n"
         "                    distance km, total / driving / stop time s, average speed km/h,\n"
         "                    average driving speed km/h, max speed km/h, stops, elevation gain / loss m\n"
         "    --csv           print CSV instead (one header line, units in the column names)\n"
         "  --help, -h        this text\n"
         "\n"
         "CYCLE is a library name (see 'phevsim cycle list') or the path of a CSV file; an\n"
         "argument containing '/' or ending in .csv is a file path, anything else a library name.\n"
         "\n"
         "A cycle CSV has a one-line header and the columns\n"
         "  time_s                strictly increasing, any spacing\n"
         "  speed_kmh | speed_mps >= 0 (speed_kmh is used when both are present)\n"
         "  optional grade, the first present of: grade_frac (rise/run), grade_pct,\n"
         "  altitude_m, rel_altitude_m (grade = altitude change / distance travelled;\n"
         "  altitude changes while standing are ignored); |grade| <= 0.5.\n"
         "Lines starting with '#' are comments. Files breaking these rules are rejected\n"
         "with file:line. The cycle's name is the file name without .csv.\n"
         "\n"
         "Definitions: distance by trapezoidal integration of the speed; a stop is a fall from\n"
         ">= 0.1 km/h to < 0.1 km/h (the final stop included); each sample counts for the\n"
         "interval it starts (the last sample for the interval it ends), so stop time of a\n"
         "1 Hz table = samples below 0.1 km/h and driving + stop time = total time + 1 s.\n"
         "\n"
         "The library is read from $PHEVSIM_DATA_DIR/plant/data/cycles when PHEVSIM_DATA_DIR is\n"
         "set, else from the source tree phevsim was built from. See docs/cycles.md.\n"
         "\n"
         "Exit status: 0 on success, 2 on a bad command line, an unknown cycle or a bad file.\n";
}

int run_cycle_command(const std::vector<std::string>& args) {
  for (const auto& a : args) {
    if (a == "--help" || a == "-h") {
      std::cout << cycle_command_usage();
      return 0;
    }
  }
  if (args.empty()) {
    throw Error(ErrorCode::kInput, "cycle: missing command (list or stats); see 'phevsim cycle --help'");
  }
  if (args[0] == "list") {
    if (args.size() > 1) {
      throw Error(ErrorCode::kInput,
                  "cycle list: unexpected argument '" + args[1] + "'; see 'phevsim cycle --help'");
    }
    return run_list();
  }
  if (args[0] == "stats") return run_stats(args);
  throw Error(ErrorCode::kInput,
              "cycle: unknown command '" + args[0] + "' (allowed: list, stats); see 'phevsim cycle --help'");
}

}  // namespace phevsim
