#include "services/content_store.h"

#include <google/protobuf/text_format.h>
#include <openssl/evp.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "controller/fuzzy_ml.h"
#include "controller/soc_predictor.h"
#include "orchestrator/core/config_loader.h"
#include "plant/common/data_root.h"
#include "plant/common/error.h"
#include "plant/common/files.h"
#include "plant/cycles/drive_cycle.h"

namespace phevsim::services {
namespace {
namespace pb = google::protobuf;

constexpr const char* kBytesFile = "content";       // <dir>/<sha256>/content: the bytes
constexpr const char* kLocalizedDir = "localized";  // <dir>/localized/<sha256>/<name>: a vehicle localized
constexpr const char* kFuzzyMl = "fuzzy_ml";

bool is_lower_hex(const std::string& s) {
  for (char c : s) {
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return true;
}

std::string file_name_of(const std::string& path) { return std::filesystem::path(path).filename().string(); }

// The references a message names, in field order.
std::vector<ContentRef> refs_in(pb::Message* m) {
  std::vector<ContentRef> refs;
  for_each_file_field(m, [&](const pb::FieldDescriptor&, std::string* file) {
    ContentRef ref;
    if (parse_content_ref(*file, &ref)) refs.push_back(ref);
  });
  return refs;
}

config::VehicleSpec parse_vehicle(const std::string& text, const ContentRef& ref) {
  config::VehicleSpec v;
  if (!pb::TextFormat::ParseFromString(text, &v)) {
    throw Error(ErrorCode::kInput, content_ref_text(ref) + ": not a vehicle file");
  }
  return v;
}

std::string print(const pb::Message& m) {
  std::string text;
  pb::TextFormat::PrintToString(m, &text);
  return text;
}

}  // namespace

std::string sha256_hex(const std::string& bytes) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, EVP_sha256(), nullptr) != 1) {
    throw Error(ErrorCode::kRuntime, "SHA-256 failed (OpenSSL)");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  constexpr unsigned kNibbleBits = 4;
  constexpr unsigned kNibbleMask = 0xf;
  std::string hex;
  hex.reserve(2 * length);
  for (unsigned int i = 0; i < length; ++i) {
    hex += kHex[digest[i] >> kNibbleBits];
    hex += kHex[digest[i] & kNibbleMask];
  }
  return hex;
}

std::string content_ref_text(const ContentRef& ref) { return kContentScheme + ref.sha256 + "/" + ref.name; }

bool parse_content_ref(const std::string& text, ContentRef* out) {
  const std::string scheme = kContentScheme;
  if (text.compare(0, scheme.size(), scheme) != 0) return false;
  const std::string rest = text.substr(scheme.size());
  const size_t slash = rest.find('/');
  ContentRef ref;
  ref.sha256 = rest.substr(0, slash);
  ref.name = slash == std::string::npos ? std::string() : rest.substr(slash + 1);
  const bool good = ref.sha256.size() == kSha256HexLength && is_lower_hex(ref.sha256) && !ref.name.empty() &&
                    ref.name.size() <= kContentNameMaxLength && ref.name.find('/') == std::string::npos &&
                    ref.name != "." && ref.name != "..";
  if (!good) {
    throw Error(ErrorCode::kInput, "'" + text + "': a content reference is " + scheme + "<" +
                                       std::to_string(kSha256HexLength) + " lower-case hex digits>/<file name>");
  }
  *out = ref;
  return true;
}

ContentStore::ContentStore(std::string dir) : dir_(std::move(dir)) {}

std::string ContentStore::default_dir() {
  const auto set = [](const char* name) {
    const char* v = std::getenv(name);
    return v != nullptr && v[0] != '\0' ? std::string(v) : std::string();
  };
  if (const std::string d = set(kCacheDirEnv); !d.empty()) return absolute_normal_path(d);
  if (const std::string d = set("XDG_CACHE_HOME"); !d.empty()) return join_path(d, "phevsim/content");
  if (const std::string d = set("HOME"); !d.empty()) return join_path(d, ".cache/phevsim/content");
  throw Error(ErrorCode::kConfig, std::string("no folder for the content cache: set ") + kCacheDirEnv);
}

std::string ContentStore::folder_of(const std::string& sha256) const { return join_path(dir_, sha256); }

ContentRef ContentStore::put(const std::string& bytes, const std::string& name) {
  ContentRef ref{sha256_hex(bytes), name};
  if (!has(ref.sha256)) {
    make_directories(folder_of(ref.sha256));
    write_file_atomically(join_path(folder_of(ref.sha256), kBytesFile), bytes);
  }
  return ref;
}

ContentRef ContentStore::put_file(const std::string& path) {
  auto it = by_path_.find(path);
  if (it != by_path_.end()) return it->second;
  const ContentRef ref = put(read_file(path), file_name_of(path));
  by_path_[path] = ref;
  return ref;
}

void ContentStore::put_verified(const std::string& sha256, const std::string& bytes) {
  const std::string got = sha256_hex(bytes);
  if (got != sha256) {
    throw Error(ErrorCode::kInput,
                "content " + sha256 + ": the " + std::to_string(bytes.size()) + " bytes received hash to " + got);
  }
  put(bytes, kBytesFile);
}

bool ContentStore::has(const std::string& sha256) const {
  return file_exists(join_path(folder_of(sha256), kBytesFile));
}

std::string ContentStore::read(const std::string& sha256) const {
  if (!has(sha256)) throw Error(ErrorCode::kInput, "content " + sha256 + " is not in the cache " + dir_);
  return read_file(join_path(folder_of(sha256), kBytesFile));
}

std::string ContentStore::path_of(const ContentRef& ref) const {
  const std::string path = join_path(folder_of(ref.sha256), ref.name);
  if (file_exists(path)) return path;
  write_file_atomically(path, read(ref.sha256));
  return path;
}

config::ScenarioSpec bundle_scenario(const config::ScenarioSpec& spec, ContentStore& store) {
  config::ScenarioSpec out = spec;
  // The vehicle as simulated, shipped as a file of its own.
  config::VehicleSpec vehicle = resolve_vehicle(
      spec.vehicle_file(), spec.has_vehicle_override() ? &spec.vehicle_override() : nullptr, "the scenario");
  // Defaults a worker would otherwise take from its own data library.
  config::ControllerSpec* c = out.mutable_controller();
  if (c->name() == kFuzzyMl) {
    config::FuzzyMlSpec* f = c->mutable_fuzzy_ml();
    if (!f->has_rules_file()) f->set_rules_file(default_fuzzy_rules_path());
    if (!f->has_model_file()) {
      f->set_model_file(vehicle.has_soc_forecaster_file() ? vehicle.soc_forecaster_file()
                                                          : default_soc_predictor_path());
    }
  }
  if (out.cycle().source_case() == config::CycleSpec::kLibrary) {
    out.mutable_cycle()->set_file(library_cycle_file(out.cycle().library()));
  }
  const auto by_content = [&](const pb::FieldDescriptor&, std::string* file) {
    ContentRef already;
    if (!parse_content_ref(*file, &already)) *file = content_ref_text(store.put_file(*file));
  };
  for_each_file_field(&vehicle, by_content);
  out.set_vehicle_file(content_ref_text(store.put(print(vehicle), file_name_of(spec.vehicle_file()))));
  out.clear_vehicle_override();
  for_each_file_field(&out, by_content);
  return out;
}

std::vector<std::string> missing_content(const config::ScenarioSpec& shipped, const ContentStore& store) {
  config::ScenarioSpec spec = shipped;
  std::vector<ContentRef> refs = refs_in(&spec);
  ContentRef vehicle;
  if (parse_content_ref(spec.vehicle_file(), &vehicle) && store.has(vehicle.sha256)) {
    config::VehicleSpec v = parse_vehicle(store.read(vehicle.sha256), vehicle);
    for (const ContentRef& r : refs_in(&v)) refs.push_back(r);
  }
  std::vector<std::string> missing;
  std::set<std::string> seen;
  for (const ContentRef& r : refs) {
    if (!store.has(r.sha256) && seen.insert(r.sha256).second) missing.push_back(r.sha256);
  }
  return missing;
}

config::ScenarioSpec localize_scenario(const config::ScenarioSpec& shipped, const ContentStore& store) {
  config::ScenarioSpec out = shipped;
  const auto local = [&](const pb::FieldDescriptor&, std::string* file) {
    ContentRef ref;
    if (parse_content_ref(*file, &ref)) *file = store.path_of(ref);
  };
  ContentRef vehicle_ref;
  if (parse_content_ref(out.vehicle_file(), &vehicle_ref)) {
    config::VehicleSpec vehicle = parse_vehicle(store.read(vehicle_ref.sha256), vehicle_ref);
    for_each_file_field(&vehicle, local);
    const std::string dir = join_path(join_path(store.dir(), kLocalizedDir), vehicle_ref.sha256);
    const std::string path = join_path(dir, vehicle_ref.name);
    const std::string text = print(vehicle);
    if (!file_exists(path) || read_file(path) != text) {
      make_directories(dir);
      write_file_atomically(path, text);
    }
    out.set_vehicle_file(path);
  }
  for_each_file_field(&out, local);
  return out;
}

config::ScenarioSpec received_scenario(const config::ScenarioSpec& shipped, const ContentStore& store,
                                       const std::string& where) {
  config::ScenarioSpec spec = localize_scenario(shipped, store);
  validate_config(where, ".", &spec);
  return spec;
}

}  // namespace phevsim::services
