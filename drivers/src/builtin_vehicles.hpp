#pragma once
#include <string_view>
#include <vector>

namespace gannet::drivers::detail {

struct BuiltinVehicleFile {
  std::string_view name;
  std::string_view path;  ///< repository path of the file it was generated from
  std::string_view json;
};

const std::vector<BuiltinVehicleFile>& builtin_vehicle_files();

}  // namespace gannet::drivers::detail
