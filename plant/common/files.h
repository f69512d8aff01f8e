// Files and folders: the one place that writes a finished file, creates folders and
// makes paths absolute. Every writer of results goes through here, so that a reader
// never sees half a file (DESIGN rule 5, docs/architecture.md).
#pragma once

#include <string>

namespace phevsim {

// Writes `text` to `path` through `path`.partial.<pid> and a rename: `path` is either
// the old file or the whole new one, also when several processes write the same path
// at once (a content cache shared by a farm's processes). Throws Error(kIo) naming the
// path; nothing is left behind on failure.
constexpr const char* kPartialSuffix = ".partial.";
void write_file_atomically(const std::string& path, const std::string& text);

// The whole file as bytes; throws Error(kInput) naming the path.
std::string read_file(const std::string& path);

// Creates a folder and its parents (existing ones are fine); throws Error(kIo).
void make_directories(const std::string& path);

// `path` made absolute against the working directory and normalised ("a/./b/.." -> "a").
std::string absolute_normal_path(const std::string& path);

// True when `path` names an existing regular file.
bool file_exists(const std::string& path);

// An output folder belongs to one writer at a time: the holder keeps an exclusive
// lock (flock) on `<folder>/.phevsim.lock`, which names it ("pid PID on host HOST").
// The kernel drops the lock of a process that dies, so a lock file left by a dead
// holder is taken over (with a message on stderr). Creates the folder, and removes
// it again at the end if it made it and nothing was written into it.
class FolderLock {
 public:
  static constexpr const char* kFileName = ".phevsim.lock";
  // Throws Error(kConfig) naming the holder when another live process holds the
  // folder, Error(kIo) when the lock file cannot be made.
  explicit FolderLock(const std::string& folder);
  ~FolderLock();  // removes the lock file
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  std::string folder_;
  std::string path_;
  int fd_ = -1;
  bool created_ = false;  // the folder did not exist before
};

}  // namespace phevsim
