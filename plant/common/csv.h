// Reading numeric CSV tables with a one-line header (units in the column names).
#pragma once

#include <string>
#include <vector>

namespace phevsim {

// A numeric table read from a file. Rows keep their 1-based line numbers so that
// callers can name the offending line.
struct CsvTable {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;  // rows[i][j] = column j of data row i
  std::vector<int> line_numbers;          // line of rows[i] in the file

  // Index of a column; throws Error(kInput) naming the file and the columns it has.
  int column(const std::string& name) const;
  bool has_column(const std::string& name) const;
  // All values of one column.
  std::vector<double> values(const std::string& name) const;
};

// Reads a CSV whose every cell in the given columns is a finite number. Columns not
// listed in `numeric_columns` may hold text (they are read as NaN). Throws
// Error(kInput) with "file:line: ..." on a missing file, a short row or a bad number.
CsvTable read_csv(const std::string& path, const std::vector<std::string>& numeric_columns);

}  // namespace phevsim
