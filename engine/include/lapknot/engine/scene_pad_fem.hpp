#pragma once
// The optional "deformable" block of a scene's box pad (docs/pad.md): the silicone and mesh of a
// deformable block around the pad's slit, read strictly into a physics::PadFemDefinition placed on
// that slit (its centre, direction, length, opening and the pad's thickness). Parsed and checked
// with the scene; not yet stepped with the thread (docs/pad.md, "Integration").
#include <optional>

#include "lapknot/engine/json_reader.hpp"
#include "lapknot/physics/environment.hpp"
#include "lapknot/physics/pad_fem_definition.hpp"

namespace lapknot::engine {

// Reads root["environment"]["pad"]["deformable"] if present (std::nullopt otherwise); pad is the
// rigid pad already read from the same object. Throws lapknot::InputError naming the file, the
// field (e.g. environment.pad.deformable.material.poisson_ratio) and the allowed range.
std::optional<physics::PadFemDefinition> parse_deformable_pad(const Reader& root,
                                                              const std::optional<physics::EnvironmentDefinition>& environment);

}  // namespace lapknot::engine
