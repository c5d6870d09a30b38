#include "gannet/math/diagnostic.hpp"

namespace gannet::math {

std::string Diagnostic::to_string() const {
  std::string out;
  if (!source.empty()) out += source + ": ";
  if (!pointer.empty()) out += pointer + ": ";
  out += message;
  if (!code.empty()) out += " [" + code + "]";
  return out;
}

}  // namespace gannet::math
