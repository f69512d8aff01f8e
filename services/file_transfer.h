// Files by content over DDS (docs/farms.md, "What a worker needs"): a worker asks for
// the content its store lacks (FileRequest), the farm answers from its store
// (FileChunk), the worker checks the hash and keeps the file. Both sides run on their
// node's owner thread: the readers only hand samples over (docs/architecture.md rule 2).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "phevsim_ddsPubSubTypes.h"
#include "services/content_store.h"
#include "services/node.h"

namespace phevsim::services {

// A file larger than this is refused by the receiver (a bound on what a peer can make
// a worker hold in memory).
constexpr uint64_t kFileMaxBytes = 256ull * 1024ull * 1024ull;
// An unanswered request is sent again this often: a request written before the farm's
// reader matched is lost (volatile).
constexpr int kFileRequestRetry_ms = 500;
// A file still missing this long after it was first asked for fails the scenario (the
// farm that assigned it does not hold it).
constexpr int kFileWait_ms = 30000;

// The worker's side.
class FileFetcher {
 public:
  FileFetcher(Node& node, ContentStore& store, std::string requester);
  // True when every file `shipped` names is in the store; else asks for the missing
  // ones (again after kFileRequestRetry_ms) and returns false. Throws Error(kInput)
  // naming a file asked for kFileWait_ms ago and still missing.
  bool ready(const config::ScenarioSpec& shipped);
  // Takes the chunks received; a complete file is checked and stored. A file that fails
  // its check is dropped and asked for again (logged).
  void receive();

 private:
  struct Partial {
    uint64_t size = 0;
    uint32_t count = 0;
    std::vector<std::string> chunks;
    std::vector<bool> got;
    uint32_t received = 0;
  };
  Writer<dds::FileRequest>& requests_;
  Reader<dds::FileChunk>& chunks_;
  ContentStore& store_;
  std::string requester_;
  struct Asked {
    std::chrono::steady_clock::time_point first, last;
  };
  std::map<std::string, Asked> asked_;  // sha256 -> when requested
  std::map<std::string, Partial> partial_;
  std::vector<dds::FileChunk> in_;
};

// The farm's side: answers every request for content its store holds.
class FileServer {
 public:
  FileServer(Node& node, const ContentStore& store);
  void serve();

 private:
  Reader<dds::FileRequest>& requests_;
  Writer<dds::FileChunk>& chunks_;
  const ContentStore& store_;
  std::vector<dds::FileRequest> in_;
  dds::FileChunk out_;
};

}  // namespace phevsim::services
