#include "plant/common/table.h"

#include <algorithm>
#include <string>

#include "plant/common/error.h"

namespace phevsim {
namespace {

void check_increasing(const std::vector<double>& v, const char* what, const char* axis) {
  if (v.size() < 2) {
    throw Error(ErrorCode::kInput, std::string(what) + ": axis " + axis + " needs at least 2 breakpoints");
  }
  for (size_t i = 1; i < v.size(); ++i) {
    if (!(v[i] > v[i - 1])) {
      throw Error(ErrorCode::kInput, std::string(what) + ": axis " + axis +
                                         " must be strictly increasing (breakpoint " + std::to_string(i) + ": " +
                                         std::to_string(v[i]) + " after " + std::to_string(v[i - 1]) + ")");
    }
  }
}

}  // namespace

void locate(const std::vector<double>& grid, double v, int* index, double* weight) {
  const int n = static_cast<int>(grid.size());
  if (v <= grid[0]) {
    *index = 0;
    *weight = 0.0;
    return;
  }
  if (v >= grid[n - 1]) {
    *index = n - 2;
    *weight = 1.0;
    return;
  }
  const auto it = std::upper_bound(grid.begin(), grid.end(), v);
  const int i = static_cast<int>(it - grid.begin()) - 1;
  *index = i;
  *weight = (v - grid[i]) / (grid[i + 1] - grid[i]);
}

Table1D::Table1D(std::vector<double> x, std::vector<double> y, const char* what) : x_(std::move(x)), y_(std::move(y)) {
  check_increasing(x_, what, "x");
  if (x_.size() != y_.size()) throw Error(ErrorCode::kInput, std::string(what) + ": x and y sizes differ");
}

double Table1D::operator()(double x) const {
  int i;
  double w;
  locate(x_, x, &i, &w);
  return y_[i] + w * (y_[i + 1] - y_[i]);
}

Table2D::Table2D(std::vector<double> x, std::vector<double> y, std::vector<double> z, const char* what)
    : x_(std::move(x)), y_(std::move(y)), z_(std::move(z)) {
  check_increasing(x_, what, "x");
  check_increasing(y_, what, "y");
  if (z_.size() != x_.size() * y_.size()) {
    throw Error(ErrorCode::kInput, std::string(what) + ": grid has " + std::to_string(x_.size()) + " x " +
                                       std::to_string(y_.size()) + " points but " + std::to_string(z_.size()) +
                                       " values");
  }
}

double Table2D::operator()(double x, double y) const {
  int i, j;
  double wx, wy;
  locate(x_, x, &i, &wx);
  locate(y_, y, &j, &wy);
  const size_t ny = y_.size();
  const double z00 = z_[i * ny + j], z01 = z_[i * ny + j + 1];
  const double z10 = z_[(i + 1) * ny + j], z11 = z_[(i + 1) * ny + j + 1];
  return (1 - wx) * ((1 - wy) * z00 + wy * z01) + wx * ((1 - wy) * z10 + wy * z11);
}

}  // namespace phevsim
