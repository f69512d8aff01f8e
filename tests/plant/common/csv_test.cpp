// read_grid: the one reader of the engine, machine and cell maps.
#include "plant/common/csv.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "plant/common/error.h"

namespace phevsim {
namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// The message of the Error(kInput) that reading `path` throws ("" when none).
std::string grid_error(const std::string& path) {
  try {
    read_grid(path, "x_m", "y_s", {"z_kg"});
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    return e.what();
  }
  return "";
}

TEST(ReadGrid, RowsInAnyOrderLandOnTheirGridPoint) {
  // Rows shuffled; z = 10 x + y names each point.
  const std::string path =
      write_temp("grid_ok.csv", "x_m,y_s,z_kg\n2,5,25\n1,7,17\n# a comment\n1,5,15\n2,7,27\n3,5,35\n3,7,37\n");
  const CsvGrid g = read_grid(path, "x_m", "y_s", {"z_kg"});
  ASSERT_EQ(g.row_axis, (std::vector<double>{1, 2, 3}));
  ASSERT_EQ(g.column_axis, (std::vector<double>{5, 7}));
  const std::vector<double> z = g.values("z_kg");
  ASSERT_EQ(z.size(), 6u);
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = 0; j < 2; ++j) {
      EXPECT_EQ(z[i * 2 + j], 10 * g.row_axis[i] + g.column_axis[j]) << i << "," << j;
      EXPECT_EQ(g.table.rows[g.row_of[i * 2 + j]][0], g.row_axis[i]);
    }
  }
}

TEST(ReadGrid, DuplicatePointNamesBothLines) {
  const std::string what = grid_error(write_temp("grid_dup.csv", "x_m,y_s,z_kg\n1,5,0\n1,7,0\n2,5,0\n2,7,0\n1,7,9\n"));
  EXPECT_NE(what.find("grid_dup.csv:6:"), std::string::npos) << what;
  EXPECT_NE(what.find("line 3"), std::string::npos) << what;
}

TEST(ReadGrid, IncompleteGridNamesTheMissingPoint) {
  const std::string what = grid_error(write_temp("grid_hole.csv", "x_m,y_s,z_kg\n1,5,0\n1,7,0\n2,5,0\n"));
  EXPECT_NE(what.find("grid_hole.csv"), std::string::npos) << what;
  EXPECT_NE(what.find("x_m=2"), std::string::npos) << what;
  EXPECT_NE(what.find("y_s=7"), std::string::npos) << what;
}

TEST(ReadGrid, AnAxisOfOneValueIsRejected) {
  const std::string what = grid_error(write_temp("grid_line.csv", "x_m,y_s,z_kg\n1,5,0\n2,5,0\n"));
  EXPECT_NE(what.find("grid_line.csv"), std::string::npos) << what;
  EXPECT_NE(what.find("y_s"), std::string::npos) << what;
}

TEST(ReadGrid, ABadNumberNamesFileAndLine) {
  const std::string what = grid_error(write_temp("grid_nan.csv", "x_m,y_s,z_kg\n1,5,0\n1,7,abc\n"));
  EXPECT_NE(what.find("grid_nan.csv:3:"), std::string::npos) << what;
}

}  // namespace
}  // namespace phevsim
