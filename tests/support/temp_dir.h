// A temporary folder for a test, removed with everything in it at the end.
#pragma once

#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace phevsim::testing {

class TempDir {
 public:
  TempDir() {
    char pattern[] = "/tmp/phevsim-test-XXXXXX";
    path_ = ::mkdtemp(pattern);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = file(name);
    std::filesystem::create_directories(std::filesystem::path(p).parent_path());
    std::ofstream(p) << text;
    return p;
  }

 private:
  std::string path_;
};

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// True when a write of `path` left its temporary file behind (write_file_atomically's
// `path`.partial.<pid>).
inline bool left_partial_file(const std::string& path) {
  const std::filesystem::path p(path);
  const std::string stem = p.filename().string() + ".partial";
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(p.parent_path(), ec)) {
    if (entry.path().filename().string().rfind(stem, 0) == 0) return true;
  }
  return false;
}

inline std::string source_path(const std::string& relative) { return std::string(PHEVSIM_SOURCE_DIR) + "/" + relative; }

}  // namespace phevsim::testing
