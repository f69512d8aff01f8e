// Files and folders: the one place that writes a finished file, creates folders and
// makes paths absolute. Every writer of results goes through here, so that a reader
// never sees half a file (DESIGN rule 5, docs/architecture.md).
#pragma once

#include <string>

namespace phevsim {

// Writes `text` to `path` through `path`.partial and a rename: `path` is either the
// old file or the whole new one. Throws Error(kIo) naming the path; nothing is left
// behind on failure.
void write_file_atomically(const std::string& path, const std::string& text);

// Creates a folder and its parents (existing ones are fine); throws Error(kIo).
void make_directories(const std::string& path);

// `path` made absolute against the working directory and normalised ("a/./b/.." -> "a").
std::string absolute_normal_path(const std::string& path);

// True when `path` names an existing regular file.
bool file_exists(const std::string& path);

}  // namespace phevsim
