#include "plant/common/data_root.h"

#include <cstdlib>

#ifndef PHEVSIM_SOURCE_DIR
#error "PHEVSIM_SOURCE_DIR (the repository root, a string) must be defined by the build"
#endif

namespace phevsim {

std::string data_root() {
  const char* from_environment = std::getenv("PHEVSIM_DATA_DIR");
  if (from_environment != nullptr && from_environment[0] != '\0') return from_environment;
  return PHEVSIM_SOURCE_DIR;
}

std::string join_path(const std::string& base_dir, const std::string& file) {
  if (base_dir.empty() || (!file.empty() && file[0] == '/')) return file;
  if (base_dir.back() == '/') return base_dir + file;
  return base_dir + "/" + file;
}

}  // namespace phevsim
