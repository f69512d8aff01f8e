#include "plant/common/error.h"

#include <cstdio>

namespace phevsim {

namespace {
std::string table_line(const ExitStatusRow& row) {
  char status[16];
  std::snprintf(status, sizeof status, "  %-4d", exit_code(row.status));
  return status + std::string(row.meaning) + "\n";
}
}  // namespace

std::string exit_status_table_text() {
  std::string text;
  for (const ExitStatusRow& row : kExitStatusTable) text += table_line(row);
  return text;
}

std::string exit_status_lines(std::initializer_list<ExitStatus> statuses) {
  std::string text = "exit status:\n";
  for (const ExitStatusRow& row : kExitStatusTable) {
    for (ExitStatus s : statuses) {
      if (s == row.status) text += table_line(row);
    }
  }
  return text;
}

}  // namespace phevsim
