#pragma once
// The primitives' reference, generated from their registry (primitives/): the step
// definitions of missions/plan.schema.json and the kind table of docs/plans.md. The registry is
// the single source; a test fails when the committed files differ from what this generates
// (`gannet plan reference --write` regenerates both).

#include <string>
#include <string_view>

namespace gannet::missions {

/// `schema_text` (plan.schema.json) with every primitive step of `$defs/step/oneOf` replaced
/// by the registry's, in registry order, the other entries (parallel, repeat) kept. Throws
/// std::invalid_argument if the text is not such a schema.
[[nodiscard]] std::string regenerate_plan_schema(std::string_view schema_text);

/// `markdown` (docs/plans.md) with the text between the markers
/// `<!-- primitives:begin -->` and `<!-- primitives:end -->` replaced by the registry's kind
/// table (kind, parameters with units, defaults and ranges, tasks it starts, what it does).
/// Throws std::invalid_argument if the markers are missing.
[[nodiscard]] std::string regenerate_plans_doc(std::string_view markdown);

}  // namespace gannet::missions
