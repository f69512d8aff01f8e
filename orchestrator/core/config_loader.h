// Loading configuration files (Protobuf text format) with validation done once, at
// load (docs/architecture.md rule 4): syntax, unknown fields, required fields, ranges and
// referenced files. Every error names file, line and field and throws Error(kConfig).
#pragma once

#include <google/protobuf/message.h>

#include <functional>
#include <string>

#include "plant/cycles/drive_cycle.h"
#include "plant/vehicle.h"
#include "scenario.pb.h"
#include "vehicle.pb.h"

namespace phevsim {

// Parses `path` into `message` and validates it against the schema's options
// (phevsim.config.min / max / required / is_file; files relative to the file's folder).
// Afterwards every (is_file) field holds an absolute path.
void load_config_file(const std::string& path, google::protobuf::Message* message);

// Validates a message built in memory (a farm's expanded scenario) the way
// load_config_file validates a file: `where` names it in errors (no line numbers);
// (is_file) fields are resolved against `base_dir` and made absolute.
void validate_config(const std::string& where, const std::string& base_dir, google::protobuf::Message* message);

// The field of `message` nearest to `name` (edit distance), "" when none is within
// a typo's reach (about one edit in three characters): the "did you mean" of an
// unknown field.
std::string nearest_field_name(const google::protobuf::Descriptor& message, const std::string& name);

// Calls `visit` with every (is_file) string field set in `message` and its nested
// messages (the field and its value, which `visit` may rewrite).
void for_each_file_field(google::protobuf::Message* message,
                         const std::function<void(const google::protobuf::FieldDescriptor&, std::string*)>& visit);

// The folder of a path ("." for a bare file name).
std::string parent_dir(const std::string& path);

// Merges `patch` into `into` as protobuf's MergeFrom does (a set scalar replaces, a
// message merges field by field, a oneof member replaces the other member), except that
// a repeated field given in `patch` replaces the list of `into` whole instead of being
// appended to it. Both are of one type.
void merge_replacing_lists(const google::protobuf::Message& patch, google::protobuf::Message* into);

// The vehicle a scenario simulates: the vehicle file (loaded and validated) with the
// scenario's vehicle_override (when not null) merged over it by merge_replacing_lists,
// then validated again like a vehicle file (required fields, ranges, the SOC window);
// errors name the file and "with the vehicle_override of <override_where>". The
// override's own ranges and its line are checked when the scenario is loaded.
config::VehicleSpec resolve_vehicle(const std::string& vehicle_path, const config::VehicleSpec* override_spec,
                                    const std::string& override_where);

// A scenario with everything it names loaded and checked.
struct LoadedScenario {
  std::string path;
  std::string vehicle_path;
  config::ScenarioSpec spec;
  config::VehicleSpec vehicle;
  DriveCycle cycle;
  SampledCycle sampled;
};

// Loads the scenario, its vehicle file and its cycle; checks the controller name,
// rejects a parameter block of a controller not selected and cross-field rules (SOC
// window). output.directory, when given, is made absolute against the scenario's
// folder like every other path in the file. Throws Error(kConfig / kInput).
LoadedScenario load_scenario(const std::string& path);
// The same for a scenario already parsed and validated (validate_config: every file
// field absolute); `where` names it in errors.
LoadedScenario load_scenario_spec(config::ScenarioSpec spec, const std::string& where);

// Clears the parameter blocks of controllers other than the one named: a scenario
// written out (a farm's scenario.pbtxt) then loads again with load_scenario, which
// rejects such blocks.
void drop_unselected_controller_blocks(config::ControllerSpec* controller);

// The cycle a CycleSpec names (library, file relative to `base_dir`, constant speed).
DriveCycle resolve_cycle(const config::CycleSpec& spec, const std::string& base_dir);

}  // namespace phevsim
