#include "plant/common/csv.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "plant/common/error.h"

namespace phevsim {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      cells.push_back(cell);
      cell.clear();
    } else if (c != '\r') {
      cell.push_back(c);
    }
  }
  cells.push_back(cell);
  return cells;
}

}  // namespace

int CsvTable::column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  std::string have;
  for (const auto& h : header) have += (have.empty() ? "" : ", ") + h;
  throw Error(ErrorCode::kInput, path + ": no column '" + name + "' (columns: " + have + ")");
}

bool CsvTable::has_column(const std::string& name) const {
  for (const auto& h : header) {
    if (h == name) return true;
  }
  return false;
}

std::vector<double> CsvTable::values(const std::string& name) const {
  const int c = column(name);
  std::vector<double> out;
  out.reserve(rows.size());
  for (const auto& r : rows) out.push_back(r[c]);
  return out;
}

CsvTable read_csv(const std::string& path, const std::vector<std::string>& numeric_columns) {
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::kInput, path + ": cannot open file");
  CsvTable table;
  table.path = path;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    table.header = split(line);
    break;
  }
  if (table.header.empty()) throw Error(ErrorCode::kInput, path + ": empty file, expected a header line");
  std::vector<bool> numeric(table.header.size(), false);
  for (const auto& name : numeric_columns) numeric[table.column(name)] = true;

  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto cells = split(line);
    const std::string where = path + ":" + std::to_string(line_number) + ": ";
    if (cells.size() < table.header.size()) {
      throw Error(ErrorCode::kInput, where + "expected " + std::to_string(table.header.size()) +
                                         " columns, found " + std::to_string(cells.size()));
    }
    std::vector<double> row(table.header.size(), std::nan(""));
    for (size_t j = 0; j < table.header.size(); ++j) {
      if (!numeric[j]) continue;
      const char* begin = cells[j].c_str();
      char* end = nullptr;
      const double v = std::strtod(begin, &end);
      while (end && (*end == ' ' || *end == '\t')) ++end;
      if (cells[j].empty() || end == begin || *end != '\0' || !std::isfinite(v)) {
        throw Error(ErrorCode::kInput, where + "column '" + table.header[j] + "': '" + cells[j] +
                                           "' is not a finite number");
      }
      row[j] = v;
    }
    table.rows.push_back(std::move(row));
    table.line_numbers.push_back(line_number);
  }
  if (table.rows.empty()) throw Error(ErrorCode::kInput, path + ": no data rows");
  return table;
}

}  // namespace phevsim
