// Nearest-neighbour queries over a fixed set of planar points, with removal: a uniform grid
// searched ring by ring outwards. Used where a greedy order visits thousands of points
// (survey cells), which a scan of every point per step would make quadratic.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <span>
#include <utility>
#include <vector>

namespace gannet::math {

class PointGrid {
 public:
  struct Point {
    double x = 0;
    double y = 0;
  };

  /// About two points a bucket; the points are copied.
  explicit PointGrid(std::span<const Point> points) : pts_(points.begin(), points.end()), removed_(points.size(), false) {
    if (pts_.empty()) return;
    double x_hi = -std::numeric_limits<double>::infinity(), y_hi = x_hi;
    x_lo_ = y_lo_ = std::numeric_limits<double>::infinity();
    for (const Point& p : pts_) {
      x_lo_ = std::min(x_lo_, p.x), x_hi = std::max(x_hi, p.x);
      y_lo_ = std::min(y_lo_, p.y), y_hi = std::max(y_hi, p.y);
    }
    const double extent = std::max({x_hi - x_lo_, y_hi - y_lo_, 1e-9});
    side_ = static_cast<std::size_t>(std::clamp(std::sqrt(static_cast<double>(pts_.size()) / 2.0), 1.0, 4096.0));
    size_ = extent / static_cast<double>(side_) * (1.0 + 1e-9);
    buckets_.resize(side_ * side_);
    for (std::size_t i = 0; i < pts_.size(); ++i) {
      const auto [bx, by] = bucket_of(pts_[i]);
      buckets_[bx * side_ + by].push_back(i);
    }
    left_ = pts_.size();
  }

  [[nodiscard]] std::size_t size() const noexcept { return left_; }
  [[nodiscard]] const Point& point(std::size_t i) const { return pts_[i]; }

  void remove(std::size_t i) {
    if (i < removed_.size() && !removed_[i]) removed_[i] = true, --left_;
  }

  /// The nearest point not removed (ties to the lowest index), or none when all are removed.
  /// Removed points are dropped from the buckets the search passes through.
  [[nodiscard]] std::optional<std::size_t> nearest(Point q) {
    if (left_ == 0) return std::nullopt;
    const auto [cx, cy] = bucket_of(q);
    std::size_t best = pts_.size();
    double best_d2 = std::numeric_limits<double>::infinity();
    const std::size_t last_ring = std::max({cx, cy, side_ - 1 - cx, side_ - 1 - cy});
    for (std::size_t ring = 0; ring <= last_ring; ++ring) {
      // A point in this ring or beyond is at least (ring - 1) bucket sizes from q (also when q
      // lies outside the grid and was clamped to its edge bucket).
      if (best < pts_.size() && ring >= 1) {
        const double reach = static_cast<double>(ring - 1) * size_;
        if (best_d2 < reach * reach) break;
      }
      const std::size_t lo_x = cx >= ring ? cx - ring : 0, hi_x = std::min(side_ - 1, cx + ring);
      const std::size_t lo_y = cy >= ring ? cy - ring : 0, hi_y = std::min(side_ - 1, cy + ring);
      for (std::size_t bx = lo_x; bx <= hi_x; ++bx) {
        const bool edge_x = bx + ring == cx || bx == cx + ring;
        for (std::size_t by = lo_y; by <= hi_y; ++by) {
          if (!edge_x && by + ring != cy && by != cy + ring) continue;  // inside the ring: searched
          auto& b = buckets_[bx * side_ + by];
          for (std::size_t k = 0; k < b.size();) {
            const std::size_t i = b[k];
            if (removed_[i]) {
              b[k] = b.back();
              b.pop_back();
              continue;
            }
            const double dx = pts_[i].x - q.x, dy = pts_[i].y - q.y;
            const double d2 = dx * dx + dy * dy;
            if (d2 < best_d2 || (d2 == best_d2 && i < best)) best_d2 = d2, best = i;
            ++k;
          }
        }
      }
    }
    return best < pts_.size() ? std::optional<std::size_t>(best) : std::nullopt;
  }

 private:
  std::pair<std::size_t, std::size_t> bucket_of(Point p) const {
    auto index = [&](double v, double lo) {
      const double f = (v - lo) / size_;
      return f <= 0 ? std::size_t{0} : std::min(side_ - 1, static_cast<std::size_t>(f));
    };
    return {index(p.x, x_lo_), index(p.y, y_lo_)};
  }

  std::vector<Point> pts_;
  std::vector<bool> removed_;
  std::vector<std::vector<std::size_t>> buckets_;
  std::size_t side_ = 1, left_ = 0;
  double size_ = 1, x_lo_ = 0, y_lo_ = 0;
};

}  // namespace gannet::math
