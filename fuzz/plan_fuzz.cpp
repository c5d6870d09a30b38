// libFuzzer target: checking any byte string as a plan never crashes; an invalid plan always
// comes with at least one diagnostic, a valid one is compiled and verified.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "gannet/missions/checker.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const gannet::missions::VehicleLookup vehicles = [](const std::string& name) {
    return name == "testboat" ? std::optional<gannet::missions::VehicleLimits>({2.0, 5.0}) : std::nullopt;
  };
  gannet::missions::CheckOptions options;
  options.max_states = 5000;
  options.exhaustive_states = 2000;
  const auto report = gannet::missions::check_plan(std::string_view(reinterpret_cast<const char*>(data), size),
                                                   "fuzz.json", vehicles, options);
  if (!report.valid() && report.errors.empty()) std::abort();
  return 0;
}
