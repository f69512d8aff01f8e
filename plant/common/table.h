// Interpolation tables on rectilinear grids. Lookups never allocate: they are
// used inside step functions. Outside the grid the edge value is held (a map is
// not extrapolated); limits are enforced by the callers, not by the table.
#pragma once

#include <vector>

namespace phevsim {

// y(x), piecewise linear. Breakpoints strictly increasing.
class Table1D {
 public:
  Table1D() = default;
  // Throws Error(kInput) with `what` in the message when x is not strictly increasing
  // or the sizes differ.
  Table1D(std::vector<double> x, std::vector<double> y, const char* what = "table");

  double operator()(double x) const;
  bool empty() const { return x_.empty(); }
  const std::vector<double>& x() const { return x_; }
  const std::vector<double>& y() const { return y_; }

 private:
  std::vector<double> x_;
  std::vector<double> y_;
};

// z(x, y), bilinear. z is row-major: z[i * ny + j] = z(x[i], y[j]).
class Table2D {
 public:
  Table2D() = default;
  Table2D(std::vector<double> x, std::vector<double> y, std::vector<double> z, const char* what = "map");

  double operator()(double x, double y) const;
  bool empty() const { return x_.empty(); }
  const std::vector<double>& x() const { return x_; }
  const std::vector<double>& y() const { return y_; }
  const std::vector<double>& z() const { return z_; }

 private:
  std::vector<double> x_;
  std::vector<double> y_;
  std::vector<double> z_;
};

// Index i with grid[i] <= v < grid[i+1] (clamped to [0, n-2]) and the weight of grid[i+1].
// Precondition: grid.size() >= 2, strictly increasing.
void locate(const std::vector<double>& grid, double v, int* index, double* weight);

}  // namespace phevsim
