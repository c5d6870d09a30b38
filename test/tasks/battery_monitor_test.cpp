// supervisor.battery (tasks/battery_monitor.hpp): energy drawn, return need, low and empty.
#include "gannet/tasks/battery_monitor.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace gannet::tasks {
namespace {

using namespace std::chrono_literals;

math::HullCoefficients hull() {
  math::HullCoefficients h;
  h.m11_kg = 735, h.du = 73.5, h.du2 = 14.7, h.du3 = 7.35;
  return h;
}

math::BatterySpec battery(double wh) {
  math::BatterySpec b;
  b.capacity_j = wh * math::kJoulesPerWattHour;
  b.hotel_w = 80.0;
  b.reserve_fraction = 0.15;
  return b;
}

math::NavState at(double n, double e) {
  math::NavState s;
  s.valid = true;
  s.pos_ned_m = {n, e};
  return s;
}

/// Runs `seconds` of 20 ms updates at a constant load (or until the first Fault when
/// `until_fault`); returns the Fault codes raised.
std::vector<std::string> run(BatteryMonitor& m, double seconds, double thrust_n, double surge_mps, math::Time& now,
                             bool until_fault = false) {
  std::vector<std::string> faults;
  for (int k = 0; k < static_cast<int>(seconds / 0.02 + 0.5) && !(until_fault && !faults.empty()); ++k) {
    m.set_load(thrust_n, thrust_n, surge_mps);
    m.update(now, 20ms);
    now += 20ms;
    TaskEvent e;
    while (m.poll_event(e))
      if (e.kind == TaskEventKind::Fault) faults.emplace_back(e.code);
  }
  return faults;
}

TEST(BatteryMonitor, IntegratesTheHotelLoadAndTheThrustersPower) {
  BatteryMonitor m(hull(), battery(8000));
  ASSERT_TRUE(m.configure({{"max_speed_mps", 3.8}}).empty());
  math::Time now{};
  ASSERT_TRUE(m.start(now));
  m.set_nav(at(0, 0));
  const auto faults = run(m, 100.0, 60.0, 1.2, now);
  const double power = 80.0 + 2.0 * math::thruster_power_w(battery(8000), 60.0, 1.2);
  EXPECT_NEAR(m.used_j(), power * 100.0, 1e-6 * power * 100.0);
  EXPECT_NEAR(m.mean_power_w(), power, 1e-9 * power);
  EXPECT_NEAR(m.state_of_charge(), 1.0 - power * 100.0 / (8000 * 3600.0), 1e-12);
  EXPECT_NEAR(m.endurance_s(), (m.remaining_j() - 0.15 * 8000 * 3600.0) / power, 1e-6);
  EXPECT_TRUE(faults.empty());
  EXPECT_EQ(m.return_need_j(), 0.0);  // at home
}

TEST(BatteryMonitor, LowWhenWhatIsLeftNoLongerBringsItHomeWithTheReserve) {
  // 1 kWh, 15 % reserve: 850 Wh to spend. 4 km from home the way back costs some; the
  // initial charge is set just above what that needs, and cruising drains it below.
  BatteryMonitor m(hull(), battery(1000));
  const double top = 3.8;
  const auto back = math::cheapest_transit(battery(1000), hull(), top, 4000.0);
  const double need = back.energy_j + 0.15 * 1000 * 3600.0;
  const double charge = (need + 20'000.0) / (1000 * 3600.0);  // 20 kJ above the threshold
  ASSERT_TRUE(m.configure({{"max_speed_mps", top}, {"initial_charge", charge}, {"home_north_m", 0.0}}).empty());
  math::Time now{};
  ASSERT_TRUE(m.start(now));
  m.set_nav(at(4000, 0));
  auto faults = run(m, 10.0, 60.0, 1.2, now);
  EXPECT_TRUE(faults.empty());
  EXPECT_NEAR(m.return_need_j(), back.energy_j, 1e-6 * back.energy_j);
  EXPECT_FALSE(m.low());
  // ~430 W: 20 kJ in under a minute.
  faults = run(m, 60.0, 60.0, 1.2, now, true);
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0], "battery.low");
  EXPECT_TRUE(m.low());
  EXPECT_LT(m.remaining_j(), need);
  EXPECT_GT(m.remaining_j(), need - 2.0 * m.mean_power_w());  // noticed within a period of drawing
  // Once: no second battery.low while it stays low.
  EXPECT_TRUE(run(m, 10.0, 60.0, 1.2, now).empty());
}

TEST(BatteryMonitor, AHeadCurrentOnTheWayHomeRaisesTheNeed) {
  auto need_with = [](math::Vec2 current) {
    BatteryMonitor m(hull(), battery(8000));
    EXPECT_TRUE(m.configure({{"max_speed_mps", 3.8}}).empty());
    math::Time now{};
    m.start(now);
    math::NavState s = at(2000, 0);  // home is south
    s.current_valid = true;
    s.current_ned_mps = current;
    m.set_nav(s);
    run(m, 1.0, 0.0, 0.0, now);
    return m.return_need_j();
  };
  const double calm = need_with({0, 0});
  EXPECT_GT(need_with({0.4, 0}), calm);   // flowing north: against the way home
  EXPECT_LT(need_with({-0.4, 0}), calm);  // flowing south: helping
  EXPECT_GT(need_with({0, 0.4}), calm);   // across: crabbing
}

TEST(BatteryMonitor, EmptyIsAFaultAndNoBatteryIsNotSupervised) {
  BatteryMonitor m(hull(), battery(1));  // 1 Wh
  ASSERT_TRUE(m.configure({{"max_speed_mps", 3.8}}).empty());
  math::Time now{};
  m.start(now);
  m.set_nav(at(0, 0));
  const auto faults = run(m, 60.0, 60.0, 1.2, now);
  ASSERT_EQ(faults.size(), 2u);
  EXPECT_EQ(faults[0], "battery.low");
  EXPECT_EQ(faults[1], "battery.empty");
  EXPECT_EQ(m.health().level, HealthLevel::Fault);

  BatteryMonitor none(hull(), math::BatterySpec{});
  ASSERT_TRUE(none.configure({}).empty());
  none.start(now);
  EXPECT_TRUE(run(none, 10.0, 445.0, 1.0, now).empty());
  EXPECT_EQ(none.used_j(), 0.0);
  EXPECT_EQ(none.health().reason, "battery.not_modelled");
}

}  // namespace
}  // namespace gannet::tasks
