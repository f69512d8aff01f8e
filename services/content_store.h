// Self-contained farm assignments (docs/farms.md, "What a worker needs"): a farm
// ships each scenario with every file it names by content, so that a worker host
// needs the program and nothing else.
//
// A file is named by a content reference "content:<sha256 hex>/<file name>": the
// SHA-256 of its bytes (OpenSSL's libcrypto) and the name it had (a cycle's name is its
// file name, so a run names it as a run alone does). A ContentStore is a folder of
// such files, shared by the processes of a host: the farm puts every file of its
// scenarios into its store, a worker fetches what its store lacks over DDS
// (FileRequest / FileChunk, services/file_transfer.h) and keeps it for the next farm.
//
// bundle_scenario turns a loaded scenario's absolute paths into references (the
// vehicle as simulated: its file with the scenario's vehicle_override merged in, shipped
// as a file of its own whose files are references too; a library cycle and the
// forecaster's and rules' defaults made explicit first, so that nothing is looked up in
// the worker's data library). localize_scenario turns the references back into paths
// of the local store. A localized scenario runs byte-identically to the original.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "scenario.pb.h"

namespace phevsim::services {

constexpr const char* kContentScheme = "content:";
constexpr size_t kSha256HexLength = 64;
constexpr size_t kContentNameMaxLength = 255;
// The store of this host: $PHEVSIM_CACHE_DIR, else $XDG_CACHE_HOME/phevsim/content, else
// $HOME/.cache/phevsim/content.
constexpr const char* kCacheDirEnv = "PHEVSIM_CACHE_DIR";

struct ContentRef {
  std::string sha256;  // lower-case hex
  std::string name;    // a file name: no '/', not "." or ".."
};

// SHA-256 of `bytes`, lower-case hex.
std::string sha256_hex(const std::string& bytes);

// "content:<sha256>/<name>".
std::string content_ref_text(const ContentRef& ref);
// True and `out` set when `text` is a well-formed reference; false when it is not a
// reference at all. Throws Error(kInput) for a text that starts with the scheme but is
// malformed (what is allowed in the message).
bool parse_content_ref(const std::string& text, ContentRef* out);

class ContentStore {
 public:
  // Nothing is created until a file is put.
  explicit ContentStore(std::string dir);
  static std::string default_dir();  // see kCacheDirEnv; throws Error(kConfig) if neither variable nor HOME is set
  const std::string& dir() const { return dir_; }

  // Stores `bytes` (idempotent: the same bytes are kept once); returns their reference.
  ContentRef put(const std::string& bytes, const std::string& name);
  // put() of a file's bytes under its file name, remembered by path for this store's
  // life (a farm names the same map in all its scenarios). Throws Error(kInput).
  ContentRef put_file(const std::string& path);
  // Stores bytes received for `sha256`: Error(kInput) when they do not hash to it.
  void put_verified(const std::string& sha256, const std::string& bytes);
  bool has(const std::string& sha256) const;
  // The bytes stored for `sha256`; Error(kInput) when absent.
  std::string read(const std::string& sha256) const;
  // A path of the file under its reference's name (made from the stored bytes on first
  // use); Error(kInput) naming the reference when the bytes are not here.
  std::string path_of(const ContentRef& ref) const;
  // The folder of `sha256`'s files.
  std::string folder_of(const std::string& sha256) const;

 private:
  std::string dir_;
  std::map<std::string, ContentRef> by_path_;
};

// The scenario as a worker receives it: `spec` (validated, every file absolute) with
// every file it names put into `store` and named by reference. Throws Error(kConfig /
// kInput) as loading the scenario would.
config::ScenarioSpec bundle_scenario(const config::ScenarioSpec& spec, ContentStore& store);

// The hashes a shipped scenario names that `store` lacks, each once. The vehicle's own
// files are known once the vehicle is in the store: ask again after fetching it.
std::vector<std::string> missing_content(const config::ScenarioSpec& shipped, const ContentStore& store);

// `shipped` with every reference replaced by its path in `store` (the vehicle written
// there with its references replaced). A scenario without references is returned
// unchanged. Throws Error(kInput) naming a reference whose bytes are not in the store.
config::ScenarioSpec localize_scenario(const config::ScenarioSpec& shipped, const ContentStore& store);

// What a worker or logger runs: localize_scenario, then validated like any scenario file
// (ranges, required fields, files; `where` names it in errors). Throws Error(kInput /
// kConfig).
config::ScenarioSpec received_scenario(const config::ScenarioSpec& shipped, const ContentStore& store,
                                       const std::string& where);

}  // namespace phevsim::services
