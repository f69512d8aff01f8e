// The page of `phevsim dashboard` (web/: its HTML, script and style, and uPlot from
// web/package-lock.json), compiled into the program by CMake (embed_files.cmake): the
// page needs no network and no file beside the binary.
#pragma once

#include <cstddef>

namespace phevsim::dashboard {

struct EmbeddedFile {
  const char* path;          // as requested: "/index.html", "/uPlot.iife.min.js", ...
  const char* content_type;  // its MIME type
  const unsigned char* data;
  size_t size;
};

extern const EmbeddedFile kEmbeddedFiles[];
extern const size_t kEmbeddedFileCount;

}  // namespace phevsim::dashboard
