// Fast DDS shared-memory files in /dev/shm (docs/architecture.md §6: a killed process leaves its
// `fastrtps_*` segments behind; Fast DDS installs no signal handler). The same rule
// as `fastdds shm clean`: a segment or port whose lock file no live process holds
// is a zombie and may be removed.
#pragma once

#include <set>
#include <string>
#include <vector>

namespace phevsim::services {

// Names (not paths) of the Fast DDS files in /dev/shm now.
std::set<std::string> fastdds_shm_files();

// The zombie segments and ports among the files now present that are not in
// `keep` (e.g. what existed before a run), each with its lock and mutex files.
std::vector<std::string> zombie_shm_files(const std::set<std::string>& keep = {});

// Removes zombie_shm_files(keep); returns the names removed.
std::vector<std::string> remove_zombie_shm_files(const std::set<std::string>& keep = {});

}  // namespace phevsim::services
