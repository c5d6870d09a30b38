#include "gannet/tasks/navigation_filter.hpp"

namespace gannet::tasks {

void NavigationFilter::do_start(math::Time now) noexcept {
  gps_.clear();
  heading_.clear();
  imu_.clear();
  doppler_.clear();
  thrust_.clear();
  nav_ = math::NavState{};
  on_start(now);
}

void NavigationFilter::do_update(math::Time now, math::Duration /*dt*/) noexcept {
  // Merge the five queues by measurement time. On equal stamps the order below applies:
  // commands first (they act from their stamp on), then position fixes before the
  // velocity/attitude samples of the same instant.
  for (;;) {
    math::Time best = math::Time::max();
    int which = -1;
    auto consider = [&](const auto& q, int id) {
      if (!q.empty() && q.front().stamp <= now && q.front().stamp < best) {
        best = q.front().stamp;
        which = id;
      }
    };
    consider(thrust_, 0);
    consider(gps_, 1);
    consider(heading_, 2);
    consider(imu_, 3);
    consider(doppler_, 4);
    if (which < 0) break;
    switch (which) {
      case 0:
        on_thrust(thrust_.front());
        thrust_.pop();
        break;
      case 1:
        on_gps(gps_.front());
        gps_.pop();
        break;
      case 2:
        on_heading(heading_.front());
        heading_.pop();
        break;
      case 3:
        on_imu(imu_.front());
        imu_.pop();
        break;
      default:
        on_doppler(doppler_.front());
        doppler_.pop();
        break;
    }
  }
  on_advance(now);
}

}  // namespace gannet::tasks
