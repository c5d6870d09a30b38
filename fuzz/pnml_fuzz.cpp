// libFuzzer target: the PNML reader must either return a net or throw PnmlError/NetError,
// never crash, hang or leak; a net it returns must analyse without failing.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "gannet/engine/analyser.hpp"
#include "gannet/engine/pnml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const gannet::engine::Net net = gannet::engine::read_pnml_string(text, "fuzz.pnml");
    gannet::engine::AnalysisOptions options;
    options.max_states = 2000;
    (void)gannet::engine::analyse(net, options);
  } catch (const gannet::engine::PnmlError&) {
  } catch (const gannet::engine::NetError&) {
  }
  return 0;
}
