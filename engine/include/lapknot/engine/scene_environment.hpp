#pragma once
// The optional "environment" section of a scene (docs/environment.md): instruments, pad, needle,
// an initial stitch and the contact constants, read strictly into physics::EnvironmentDefinition.
#include <optional>

#include "lapknot/engine/json_reader.hpp"
#include "lapknot/physics/environment.hpp"

namespace lapknot::engine {

// Reads root["environment"] if present (std::nullopt otherwise). initial is the thread's initial
// state: with a needle, its first node must sit at the needle's swage. Mesh paths are relative to
// the scene file's folder. Throws lapknot::InputError naming the file, the field and the range.
std::optional<physics::EnvironmentDefinition> parse_environment(const Reader& root, const physics::ThreadModel& model,
                                                                const physics::ThreadState& initial);

}  // namespace lapknot::engine
