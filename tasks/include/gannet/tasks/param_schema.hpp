#pragma once
// Parameter schemas (STYLE.md, "Parameters"): every system task and vehicle primitive declares
// the parameters it accepts — name, type, unit, default, range, description. The plan
// validator checks plans against it, the UI renders forms from it, docs are generated from it.
//
// Values inside Gannet are SI and radians; `unit` names the unit of the value the task
// receives. Conversion from plan units (degrees, knots) happens once, at the plan edge.

#include <cstdint>
#include <initializer_list>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "gannet/math/diagnostic.hpp"

namespace gannet::tasks {

enum class ParamType : std::uint8_t { Real, Integer, Boolean, Text };

/// A parameter value. Integer values are accepted where a Real is expected.
using ParamValue = std::variant<bool, std::int64_t, double, std::string>;

/// A set of named values, e.g. a plan step's "params" object after JSON decoding.
using ParamSet = std::map<std::string, ParamValue, std::less<>>;

/// Declaration of one parameter. `min`/`max` bound Real and Integer values (inclusive).
struct ParamSpec {
  std::string name;
  ParamType type = ParamType::Real;
  std::string unit;  ///< SI unit symbol ("m", "s", "m/s", "rad", "1" for dimensionless)
  ParamValue default_value = 0.0;
  std::optional<double> min;
  std::optional<double> max;
  std::string description;
};

/// The ordered list of a task's parameters. Built once at start-up; immutable after.
class ParamSchema {
 public:
  ParamSchema() = default;
  ParamSchema(std::initializer_list<ParamSpec> specs) : specs_(specs) {}

  const std::vector<ParamSpec>& specs() const noexcept { return specs_; }
  const ParamSpec* find(std::string_view name) const noexcept;

  /// Checks `values` and returns every problem: "param.unknown" (not in the schema),
  /// "param.type" (wrong type), "param.range" (outside [min, max] or not finite).
  /// Each diagnostic's pointer is "/<name>", relative to the params object; callers prefix it.
  math::Diagnostics validate(const ParamSet& values) const;

  /// `values` completed with the defaults of every parameter it does not set. Call after
  /// validate() has returned no diagnostics.
  ParamSet with_defaults(const ParamSet& values) const;

 private:
  std::vector<ParamSpec> specs_;
};

/// Reads a numeric parameter (Real or Integer) from a resolved set; `fallback` if absent.
double param_real(const ParamSet& values, std::string_view name, double fallback) noexcept;
/// Reads an Integer parameter; `fallback` if absent or not an integer.
std::int64_t param_integer(const ParamSet& values, std::string_view name, std::int64_t fallback) noexcept;
/// Reads a Boolean parameter; `fallback` if absent or not a boolean.
bool param_bool(const ParamSet& values, std::string_view name, bool fallback) noexcept;
/// Reads a Text parameter; `fallback` if absent or not text.
std::string param_text(const ParamSet& values, std::string_view name, std::string_view fallback);

std::string_view to_string(ParamType type) noexcept;

}  // namespace gannet::tasks
