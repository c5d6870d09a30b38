#include "gannet/missions/primitive_reference.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "gannet/primitives/primitive.hpp"

namespace gannet::missions {

namespace {

using nlohmann::ordered_json;
using primitives::ParamKind;
using primitives::PrimitiveKind;
using primitives::PrimitiveParam;

std::string number_text(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

ordered_json param_schema(const PrimitiveParam& p) {
  ordered_json j;
  switch (p.kind) {
    case ParamKind::Number:
    case ParamKind::Integer:
      j["type"] = p.kind == ParamKind::Integer ? "integer" : "number";
      if (p.min) j[p.exclusive_min ? "exclusiveMinimum" : "minimum"] = *p.min;
      if (p.max) j["maximum"] = *p.max;
      if (p.default_number) j["default"] = *p.default_number;
      break;
    case ParamKind::Boolean:
      j["type"] = "boolean";
      if (p.default_number) j["default"] = *p.default_number != 0.0;
      break;
    case ParamKind::Text:
    case ParamKind::TargetRef: j["type"] = "string"; break;
    case ParamKind::SignalName: j["$ref"] = "#/$defs/signal"; break;
    case ParamKind::Choice:
      j["enum"] = p.choices;
      if (p.default_text) j["default"] = *p.default_text;
      break;
    case ParamKind::Point: j["$ref"] = "#/$defs/point"; break;
    case ParamKind::PointList:
      j["type"] = "array";
      j["items"] = {{"$ref", "#/$defs/point"}};
      if (p.min_items > 0) j["minItems"] = p.min_items;
      break;
  }
  j["description"] = p.description + (p.unit.empty() ? "" : " (" + p.unit + ")");
  return j;
}

ordered_json step_schema(const PrimitiveKind& k) {
  ordered_json props;
  props["id"] = {{"$ref", "#/$defs/id"}};
  props["do"] = {{"const", k.name}};
  props["description"] = {{"type", "string"}};
  for (const PrimitiveParam& p : k.params) props[p.name] = param_schema(p);
  props["timeout_s"] = {{"type", "number"}, {"exclusiveMinimum", 0}};
  props["on_fail"] = {{"type", "string"}, {"pattern", "^(abort|continue|retry:([1-9][0-9]?|100))$"}};
  if (!k.tasks.empty()) {
    ordered_json tasks;
    for (const auto& t : k.tasks) tasks[t.task] = {{"type", "object"}};
    props["tasks"] = {{"type", "object"},
                      {"description", "parameters of the system tasks the step starts, by task name"},
                      {"properties", tasks},
                      {"additionalProperties", false}};
  }
  ordered_json required = ordered_json::array({"id", "do"});
  for (const PrimitiveParam& p : k.params)
    if (p.required) required.push_back(p.name);
  return {{"type", "object"}, {"properties", props}, {"required", required}, {"additionalProperties", false}};
}

std::string param_cell(const PrimitiveParam& p) {
  std::string s = "`" + p.name + "`";
  switch (p.kind) {
    case ParamKind::Point: s += " POINT"; break;
    case ParamKind::PointList: s += " [POINT, ...] (≥ " + std::to_string(p.min_items) + ")"; break;
    case ParamKind::Choice: {
      std::string c;
      for (const auto& x : p.choices) c += (c.empty() ? "" : "/") + ("`" + x + "`");
      s += " " + c;
      break;
    }
    case ParamKind::Boolean: s += " true/false"; break;
    case ParamKind::TargetRef: s += " (a name in `targets`)"; break;
    default: break;
  }
  if (!p.unit.empty()) s += " " + p.unit;
  if (p.min || p.max) {
    s += " in " + std::string(p.min && p.exclusive_min ? "(" : "[") + (p.min ? number_text(*p.min) : "−∞") + ", " +
         (p.max ? number_text(*p.max) : "∞") + "]";
  }
  if (p.default_number) s += ", default " + (p.kind == ParamKind::Boolean ? std::string(*p.default_number != 0 ? "true" : "false") : number_text(*p.default_number));
  else if (p.default_text) s += ", default `" + *p.default_text + "`";
  else if (!p.required) s += ", optional";
  return s;
}

}  // namespace

std::string regenerate_plan_schema(std::string_view schema_text) {
  ordered_json schema = ordered_json::parse(schema_text);
  ordered_json* one_of = nullptr;
  if (schema.contains("$defs") && schema["$defs"].contains("step") && schema["$defs"]["step"].contains("oneOf"))
    one_of = &schema["$defs"]["step"]["oneOf"];
  if (one_of == nullptr || !one_of->is_array()) throw std::invalid_argument("not a plan schema: no /$defs/step/oneOf");
  ordered_json out = ordered_json::array();
  for (const auto& k : primitives::PrimitiveRegistry::builtin().kinds()) out.push_back(step_schema(k));
  for (const auto& entry : *one_of) {
    const bool primitive = entry.contains("properties") && entry["properties"].contains("do");
    if (!primitive) out.push_back(entry);
  }
  *one_of = out;
  return schema.dump(2) + "\n";
}

std::string regenerate_plans_doc(std::string_view markdown) {
  constexpr std::string_view kBegin = "<!-- primitives:begin -->", kEnd = "<!-- primitives:end -->";
  const auto b = markdown.find(kBegin), e = markdown.find(kEnd);
  if (b == std::string_view::npos || e == std::string_view::npos || e < b)
    throw std::invalid_argument("no <!-- primitives:begin --> ... <!-- primitives:end --> markers");
  std::string table = "\n| kind | parameters (plan units) | system tasks it starts | what it does |\n|---|---|---|---|\n";
  for (const auto& k : primitives::PrimitiveRegistry::builtin().kinds()) {
    std::string params, tasks;
    for (const auto& p : k.params) params += (params.empty() ? "" : "; ") + param_cell(p);
    for (const auto& t : k.tasks)
      tasks += (tasks.empty() ? "" : ", ") + ("`" + t.task + "`") +
               (t.when_param.empty() ? "" : " (" + t.when_param + " `" + t.when_value + "`)");
    if (tasks.empty()) tasks = k.make_behaviour != nullptr ? "the loop's heading and speed controllers" : "none (the net alone)";
    table += "| `" + k.name + "` | " + params + " | " + tasks + " | " + k.description + (k.motion ? "" : " (does not hold the actuators)") + " |\n";
  }
  return std::string(markdown.substr(0, b + kBegin.size())) + table + std::string(markdown.substr(e));
}

}  // namespace gannet::missions
