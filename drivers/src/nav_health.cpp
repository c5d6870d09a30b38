#include "gannet/drivers/nav_health.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace gannet::drivers {

std::string_view nav_health_reason_name(NavHealthReason r) noexcept {
  switch (r) {
    case NavHealthReason::None: return "none";
    case NavHealthReason::Link: return "link";
    case NavHealthReason::NoData: return "no_data";
    case NavHealthReason::Stale: return "stale";
    case NavHealthReason::Garbage: return "garbage";
    case NavHealthReason::ChecksumRate: return "checksum_rate";
  }
  return "?";
}

void NavHealthMonitor::set_params(const NavHealthParams& params) noexcept {
  params_ = params;
  count_ = 0;
}

void NavHealthMonitor::observe_interval(const NavSensorCounters& c) noexcept {
  // The rhythm of the driver's fixes once it has given one (a GNSS with a heading sensor on
  // the same line stays "fresh" on headings alone otherwise), else of any sample.
  const bool position = c.fixes > 0;
  const std::uint64_t n = position ? c.fixes : c.samples;
  const math::Time stamp = position ? c.last_fix : c.last_sample;
  if (position != health_.position) {  // its first fix: from now on the fixes' rhythm counts
    health_.position = position;
    last_count_ = n, last_stamp_ = stamp;
    return;
  }
  if (n == last_count_) return;
  if (last_count_ > 0 && n > last_count_ && stamp > last_stamp_) {
    // Per sample over the batch (k fixes since the last read count as k intervals).
    const double dt = math::to_seconds(stamp - last_stamp_) / static_cast<double>(n - last_count_);
    // Slow to lengthen, so that one long gap (the silence being judged) does not become the
    // new normal; quick to shorten.
    const double alpha = dt > interval_s_ ? 0.05 : 0.3;
    interval_s_ += alpha * (dt - interval_s_);
  }
  last_count_ = n, last_stamp_ = stamp;
}

void NavHealthMonitor::update(math::Time now, const NavSensorCounters& c) noexcept {
  if (!started_) started_ = true, start_ = now;
  observe_interval(c);
  NavHealth& h = health_;
  // The window: the oldest slot no older than window_s against the counters now.
  const double step_s = params_.window_s / static_cast<double>(kSlots - 2);
  const std::size_t newest = (head_ + kSlots - 1) % kSlots;
  if (count_ == 0 || math::to_seconds(now - ring_[newest].t) >= step_s) {
    ring_[head_] = {now, c.sentences, c.checksum_failures, c.bytes, c.garbage_bytes};
    head_ = (head_ + 1) % kSlots;
    count_ = std::min(count_ + 1, kSlots);
  }
  const Slot* oldest = nullptr;
  for (std::size_t k = count_; k > 0; --k) {
    const Slot& s = ring_[(head_ + kSlots - k) % kSlots];
    if (math::to_seconds(now - s.t) <= params_.window_s + 1e-9) {
      oldest = &s;
      break;
    }
  }
  if (oldest == nullptr) oldest = &ring_[newest];
  h.window_span_s = math::to_seconds(now - oldest->t);
  h.window_sentences = c.sentences - oldest->sentences;
  h.window_checksum_failures = c.checksum_failures - oldest->checksum_failures;
  h.window_bytes = c.bytes - oldest->bytes;
  h.window_garbage_bytes = c.garbage_bytes - oldest->garbage_bytes;
  h.checksum_fraction = h.window_sentences >= params_.min_sentences
                            ? static_cast<double>(h.window_checksum_failures) / static_cast<double>(h.window_sentences)
                            : 0.0;
  h.garbage_fraction = h.window_bytes >= NavHealthParams::kMinBytes
                           ? static_cast<double>(h.window_garbage_bytes) / static_cast<double>(h.window_bytes)
                           : 0.0;
  // Hysteresis: judged bad above the threshold, good again under half of it, so that a rate
  // hovering at the threshold does not raise an alarm every period.
  auto latch = [](bool& bad, double value, double limit) {
    if (!bad && value > limit) bad = true;
    else if (bad && value < 0.5 * limit) bad = false;
  };
  latch(checksum_bad_, h.checksum_fraction, params_.max_checksum_fraction);
  latch(garbage_bad_, h.garbage_fraction, params_.max_garbage_fraction);

  h.stale_after_s = params_.stale_s > 0.0 ? params_.stale_s
                                          : std::max(NavHealthParams::kMinStale_s, NavHealthParams::kStalePeriods * interval_s_);
  const bool never = (h.position ? c.fixes : c.samples) == 0;
  const math::Time last = never ? start_ : h.position ? c.last_fix : c.last_sample;
  h.age_s = std::max(0.0, math::to_seconds(now - last));
  const bool stale = h.age_s > h.stale_after_s;

  h.message[0] = '\0';
  const int window = static_cast<int>(std::lround(params_.window_s));
  if (stale && never) {
    h.reason = NavHealthReason::NoData;
    if (c.sentences > 0)  // a receiver still acquiring: it talks, but has no fix to give
      std::snprintf(h.message.data(), h.message.size(), "%llu sentences but no sample in %.1f s",
                    static_cast<unsigned long long>(c.sentences), h.age_s);
    else
      std::snprintf(h.message.data(), h.message.size(), "no sample in %.1f s", h.age_s);
  } else if (stale) {
    h.reason = NavHealthReason::Stale;
    std::snprintf(h.message.data(), h.message.size(), "no %s for %.1f s (stale after %.1f s)",
                  h.position ? "position fix" : "sample", h.age_s, h.stale_after_s);
  } else if (garbage_bad_) {
    h.reason = NavHealthReason::Garbage;
    std::snprintf(h.message.data(), h.message.size(), "%.0f %% of the bytes form no sentence over the last %d s",
                  100.0 * h.garbage_fraction, window);
  } else if (checksum_bad_) {
    h.reason = NavHealthReason::ChecksumRate;
    std::snprintf(h.message.data(), h.message.size(), "%.0f %% checksum failures over the last %d s",
                  100.0 * h.checksum_fraction, window);
  } else if (c.state != LinkState::Connected && c.state != LinkState::Finished) {
    h.reason = NavHealthReason::Link;
    std::snprintf(h.message.data(), h.message.size(), "link %s", link_state_name(c.state).data());
  } else {
    h.reason = NavHealthReason::None;
  }
  h.level = h.reason == NavHealthReason::None ? tasks::HealthLevel::Ok : tasks::HealthLevel::Degraded;
  // The link alone does not condemn the fixes already in hand; staleness follows if it lasts.
  h.position_ok = !h.position || h.reason == NavHealthReason::None || h.reason == NavHealthReason::Link;
}

}  // namespace gannet::drivers
