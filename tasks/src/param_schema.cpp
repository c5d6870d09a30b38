#include "gannet/tasks/param_schema.hpp"

#include <cmath>
#include <sstream>

namespace gannet::tasks {
namespace {

bool type_matches(ParamType type, const ParamValue& v) noexcept {
  switch (type) {
    case ParamType::Real:
      return std::holds_alternative<double>(v) || std::holds_alternative<std::int64_t>(v);
    case ParamType::Integer:
      return std::holds_alternative<std::int64_t>(v);
    case ParamType::Boolean:
      return std::holds_alternative<bool>(v);
    case ParamType::Text:
      return std::holds_alternative<std::string>(v);
  }
  return false;
}

std::optional<double> numeric(const ParamValue& v) noexcept {
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
  return std::nullopt;
}

std::string text(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

}  // namespace

std::string_view to_string(ParamType type) noexcept {
  switch (type) {
    case ParamType::Real:
      return "real";
    case ParamType::Integer:
      return "integer";
    case ParamType::Boolean:
      return "boolean";
    case ParamType::Text:
      return "text";
  }
  return "?";
}

const ParamSpec* ParamSchema::find(std::string_view name) const noexcept {
  for (const auto& s : specs_) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

math::Diagnostics ParamSchema::validate(const ParamSet& values) const {
  math::Diagnostics out;
  for (const auto& [name, value] : values) {
    const ParamSpec* spec = find(name);
    const std::string pointer = "/" + name;
    if (spec == nullptr) {
      out.push_back({"param.unknown", pointer, "unknown parameter \"" + name + "\"", {}});
      continue;
    }
    if (!type_matches(spec->type, value)) {
      out.push_back({"param.type", pointer,
                     "parameter \"" + name + "\" must be " + std::string(to_string(spec->type)), {}});
      continue;
    }
    if (const auto x = numeric(value)) {
      const bool below = spec->min && *x < *spec->min;
      const bool above = spec->max && *x > *spec->max;
      if (!std::isfinite(*x) || below || above) {
        std::string range = "[" + (spec->min ? text(*spec->min) : std::string("-inf")) + ", " +
                            (spec->max ? text(*spec->max) : std::string("inf")) + "]";
        out.push_back({"param.range", pointer,
                       "parameter \"" + name + "\" = " + text(*x) + " " + spec->unit +
                           " is outside " + range + " " + spec->unit,
                       {}});
      }
    }
  }
  return out;
}

ParamSet ParamSchema::with_defaults(const ParamSet& values) const {
  ParamSet out = values;
  for (const auto& s : specs_) {
    if (!out.contains(s.name)) out.emplace(s.name, s.default_value);
  }
  return out;
}

double param_real(const ParamSet& values, std::string_view name, double fallback) noexcept {
  const auto it = values.find(name);
  if (it == values.end()) return fallback;
  return numeric(it->second).value_or(fallback);
}

std::int64_t param_integer(const ParamSet& values, std::string_view name, std::int64_t fallback) noexcept {
  const auto it = values.find(name);
  if (it == values.end()) return fallback;
  if (const auto* i = std::get_if<std::int64_t>(&it->second)) return *i;
  return fallback;
}

bool param_bool(const ParamSet& values, std::string_view name, bool fallback) noexcept {
  const auto it = values.find(name);
  if (it == values.end()) return fallback;
  if (const auto* b = std::get_if<bool>(&it->second)) return *b;
  return fallback;
}

std::string param_text(const ParamSet& values, std::string_view name, std::string_view fallback) {
  const auto it = values.find(name);
  if (it != values.end()) {
    if (const auto* s = std::get_if<std::string>(&it->second)) return *s;
  }
  return std::string(fallback);
}

}  // namespace gannet::tasks
