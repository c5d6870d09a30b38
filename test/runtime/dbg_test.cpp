#include "gannet/runtime/mission_runner.hpp"
#include <gtest/gtest.h>
#include <cstdio>
#include "gannet/math/frames.hpp"
#include "../support/mission_fixture.hpp"
namespace gannet::runtime {
TEST(Dbg, Dock) {
  for (const char* plan : {"dock_mothership.json", "intercept.json"}) for (int variant = 0; variant < 4; ++variant) for (std::uint64_t seed = 1; seed <= 1; ++seed) {
    test::Loaded l = test::load(test::read(test::kExamples / plan));
    if (variant & 1) l.vehicle.navigation = drivers::NavigationKind::Complementary;
    if (variant & 2) l.vehicle.thrusters.max_rate_nps = 0;
    MissionRunner runner(*l.check.mission, l.vehicle, test::options_for(l, seed));
    auto r = runner.run();
    std::printf("%s variant %d seed %d (%s, rate %.0f): %s\n", plan, variant, (int)seed, l.vehicle.name.c_str(), l.vehicle.thrusters.max_rate_nps, r.outcome.c_str());
    if (0) for (const auto& e : runner.log()) if (e.kind == "alarm" || e.name.find("fail") != std::string::npos || e.name.find("timeout") != std::string::npos) std::printf("  %.1f %s %s %s %s\n", e.t_s, e.kind.c_str(), e.name.c_str(), e.step.c_str(), e.detail.c_str());
  }
}
}
