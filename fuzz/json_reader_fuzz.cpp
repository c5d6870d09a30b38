// libFuzzer target: the JSON reader every external plan goes through (`gannet plan check`,
// the API, imports) never crashes, never recurses past its depth limit, and either returns a
// value or exactly one `plan.json` diagnostic with a position or a reason.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "gannet/missions/json_reader.hpp"

namespace {

std::size_t depth(const nlohmann::json& j) {
  std::size_t deepest = 0;
  if (j.is_array() || j.is_object())
    for (const auto& child : j) deepest = std::max(deepest, depth(child));
  return j.is_array() || j.is_object() ? deepest + 1 : 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const gannet::missions::JsonDocument doc = gannet::missions::read_json(text, "fuzz.json");
  if (doc.ok()) {
    // Safe to walk recursively: the limit holds for what was accepted.
    if (depth(doc.value) > gannet::missions::kMaxJsonDepth) std::abort();
    (void)doc.value.dump();
  } else if (doc.error->code != "plan.json" || doc.error->source != "fuzz.json" ||
             doc.error->message.rfind("malformed JSON", 0) != 0) {
    std::abort();
  }
  return 0;
}
