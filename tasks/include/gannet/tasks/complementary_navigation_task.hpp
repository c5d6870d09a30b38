#pragma once
// DELFIM's complementary filter (REFERENCE.md §1.1) as a system task: Doppler + heading +
// GPS in; position, ground velocity and water current out.

#include <optional>

#include "gannet/tasks/complementary_filter.hpp"
#include "gannet/tasks/navigation_filter.hpp"

namespace gannet::tasks {

/// System task "nav.complementary". configure() rejects designs that miss the settling
/// targets ("cf.settling"). Initialises at the first GPS fix (current 0 ± 0.5 m/s).
/// Health: Degraded "cf.gps_rejected" while fixes fail the gate (position reset to the GPS
/// after gps_reacquire_after of them, event "cf.gps_reacquired"), Degraded "cf.no_doppler"
/// when Doppler samples stop for more than 4 periods, "cf.no_heading" likewise for heading.
class ComplementaryNavigationTask final : public NavigationFilter {
 public:
  ComplementaryNavigationTask() = default;

  std::string_view name() const noexcept override { return "nav.complementary"; }
  const ParamSchema& schema() const noexcept override;
  static const ParamSchema& static_schema();

  const ComplementaryFilter& filter() const noexcept { return *cf_; }
  SettlingTimes design_settling() const noexcept { return settling_; }
  std::uint64_t gps_rejections() const noexcept { return gps_rejections_; }

 private:
  static ComplementaryFilterConfig config_from(const ParamSet& p) noexcept;
  math::Diagnostics do_validate(const ParamSet& resolved) const override;
  void do_configure(const ParamSet& p) override;
  void on_start(math::Time now) noexcept override;
  void on_gps(const math::GpsFix& s) noexcept override;
  void on_heading(const math::HeadingSample& s) noexcept override;
  void on_doppler(const math::DopplerSample& s) noexcept override;
  void on_advance(math::Time now) noexcept override;
  std::uint32_t do_state_version() const noexcept override { return 1; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  ComplementaryFilterConfig config_{};
  std::optional<ComplementaryFilter> cf_;
  SettlingTimes settling_{};
  std::int64_t reacquire_after_ = 20;
  bool have_heading_ = false;
  math::HeadingSample heading_{};
  bool have_doppler_ = false;
  math::DopplerSample doppler_{};
  std::int64_t consecutive_rejections_ = 0;
  std::uint64_t gps_rejections_ = 0;
};

}  // namespace gannet::tasks
