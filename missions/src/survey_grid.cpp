#include "gannet/missions/survey_grid.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "gannet/math/point_grid.hpp"

namespace gannet::missions {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
// Lengths below this are zero: far under GNSS resolution, far above rounding error at
// kilometre-scale coordinates.
constexpr double kLengthEps_m = 1e-6;
// A plan asking for more lines than this is a unit mistake, not a survey.
constexpr std::size_t kMaxTransects = 100000;
// Exhaustive choice of the first cell costs O(cells³); above this, start from the nearest cell.
constexpr std::size_t kMaxCellsForFullOrderSearch = 40;

Point2 operator+(Point2 a, Point2 b) { return {a.north_m + b.north_m, a.east_m + b.east_m}; }
Point2 operator-(Point2 a, Point2 b) { return {a.north_m - b.north_m, a.east_m - b.east_m}; }
Point2 operator*(double k, Point2 a) { return {k * a.north_m, k * a.east_m}; }
double dot(Point2 a, Point2 b) { return a.north_m * b.north_m + a.east_m * b.east_m; }
double cross(Point2 a, Point2 b) { return a.north_m * b.east_m - a.east_m * b.north_m; }
double norm(Point2 a) { return std::hypot(a.north_m, a.east_m); }
double distance(Point2 a, Point2 b) { return norm(a - b); }

double mod2pi(double a) {
  double r = std::fmod(a, kTwoPi);
  if (r < 0.0) r += kTwoPi;
  return r;
}

std::string fmt(double x) {
  std::array<char, 32> buf{};
  std::snprintf(buf.data(), buf.size(), "%.6g", x);
  return buf.data();
}

double squared_distance_to_segment(Point2 p, Point2 a, Point2 b) {
  const Point2 ab = b - a;
  const double len2 = dot(ab, ab);
  const double t = len2 > 0.0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  const Point2 d = p - (a + t * ab);
  return dot(d, d);
}

double distance_to_segment(Point2 p, Point2 a, Point2 b) { return std::sqrt(squared_distance_to_segment(p, a, b)); }

int orientation(Point2 a, Point2 b, Point2 c) {
  const double o = cross(b - a, c - a);
  return (o > 0.0) - (o < 0.0);
}

// p is known to be collinear with a-b.
bool within_box(Point2 a, Point2 b, Point2 p) {
  return std::min(a.north_m, b.north_m) <= p.north_m && p.north_m <= std::max(a.north_m, b.north_m) &&
         std::min(a.east_m, b.east_m) <= p.east_m && p.east_m <= std::max(a.east_m, b.east_m);
}

bool segments_touch(Point2 a, Point2 b, Point2 c, Point2 d) {
  const int o1 = orientation(a, b, c);
  const int o2 = orientation(a, b, d);
  const int o3 = orientation(c, d, a);
  const int o4 = orientation(c, d, b);
  if (o1 != o2 && o3 != o4) return true;
  return (o1 == 0 && within_box(a, b, c)) || (o2 == 0 && within_box(a, b, d)) ||
         (o3 == 0 && within_box(c, d, a)) || (o4 == 0 && within_box(c, d, b));
}

// ---- Dubins paths -------------------------------------------------------------------------
// Headings ψ are angles in the (north, east) plane, so a turn that increases ψ is a turn to
// starboard. The word formulas are the classical ones (Shkel & Lumelsky 2001) written for a
// turn "left" = increasing angle; every candidate is re-integrated and discarded unless it
// lands on the goal pose, so a degenerate case can never yield a wrong path.

enum class Seg : unsigned char { Starboard, Straight, Port };

struct Pose {
  Point2 p;
  double psi = 0;
};

struct Dubins {
  std::array<Seg, 3> type{};
  std::array<double, 3> length_m{};
  double total_m = std::numeric_limits<double>::infinity();
};

Pose advance(Pose s, Seg type, double len_m, double radius_m) {
  const double c = std::cos(s.psi);
  const double sn = std::sin(s.psi);
  switch (type) {
    case Seg::Straight:
      return {s.p + len_m * Point2{c, sn}, s.psi};
    case Seg::Starboard: {
      const Point2 centre = s.p + radius_m * Point2{-sn, c};
      const double psi = s.psi + len_m / radius_m;
      return {centre + radius_m * Point2{std::sin(psi), -std::cos(psi)}, psi};
    }
    case Seg::Port: {
      const Point2 centre = s.p + radius_m * Point2{sn, -c};
      const double psi = s.psi - len_m / radius_m;
      return {centre + radius_m * Point2{-std::sin(psi), std::cos(psi)}, psi};
    }
  }
  return s;
}

Dubins shortest_dubins(Pose from, Pose to, double radius_m) {
  const Point2 delta = to.p - from.p;
  const double d = norm(delta) / radius_m;
  const double theta = mod2pi(std::atan2(delta.east_m, delta.north_m));
  const double a = mod2pi(from.psi - theta);
  const double b = mod2pi(to.psi - theta);
  const double sa = std::sin(a);
  const double sb = std::sin(b);
  const double ca = std::cos(a);
  const double cb = std::cos(b);
  const double cab = std::cos(a - b);
  const double d2 = d * d;
  constexpr Seg L = Seg::Starboard;
  constexpr Seg S = Seg::Straight;
  constexpr Seg R = Seg::Port;

  struct Candidate {
    std::array<Seg, 3> type;
    double t, p, q;
    bool ok;
  };
  std::array<Candidate, 6> c{};
  {
    const double p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sa - sb);
    const double t1 = std::atan2(cb - ca, d + sa - sb);
    c[0] = {{L, S, L}, mod2pi(t1 - a), std::sqrt(std::max(p2, 0.0)), mod2pi(b - t1), p2 >= 0.0};
  }
  {
    const double p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sb - sa);
    const double t1 = std::atan2(ca - cb, d - sa + sb);
    c[1] = {{R, S, R}, mod2pi(a - t1), std::sqrt(std::max(p2, 0.0)), mod2pi(t1 - b), p2 >= 0.0};
  }
  {
    const double p2 = -2.0 + d2 + 2.0 * cab + 2.0 * d * (sa + sb);
    const double p = std::sqrt(std::max(p2, 0.0));
    const double t0 = std::atan2(-ca - cb, d + sa + sb) - std::atan2(-2.0, p);
    c[2] = {{L, S, R}, mod2pi(t0 - a), p, mod2pi(t0 - b), p2 >= 0.0};
  }
  {
    const double p2 = -2.0 + d2 + 2.0 * cab - 2.0 * d * (sa + sb);
    const double p = std::sqrt(std::max(p2, 0.0));
    const double t0 = std::atan2(ca + cb, d - sa - sb) - std::atan2(2.0, p);
    c[3] = {{R, S, L}, mod2pi(a - t0), p, mod2pi(b - t0), p2 >= 0.0};
  }
  {
    const double k = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0;
    const double phi = std::atan2(ca - cb, d - sa + sb);
    const double p = mod2pi(kTwoPi - std::acos(std::clamp(k, -1.0, 1.0)));
    const double t = mod2pi(a - phi + mod2pi(p / 2.0));
    c[4] = {{R, L, R}, t, p, mod2pi(a - b - t + p), std::abs(k) <= 1.0};
  }
  {
    const double k = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0;
    const double phi = std::atan2(ca - cb, d + sa - sb);
    const double p = mod2pi(kTwoPi - std::acos(std::clamp(k, -1.0, 1.0)));
    const double t = mod2pi(-a - phi + p / 2.0);
    c[5] = {{L, R, L}, t, p, mod2pi(b - a - t + p), std::abs(k) <= 1.0};
  }

  Dubins best;
  const double tol_m = 1e-6 * std::max(1.0, norm(delta) + radius_m);
  for (const Candidate& k : c) {
    if (!k.ok) continue;
    const std::array<double, 3> len{k.t * radius_m, k.p * radius_m, k.q * radius_m};
    const double total = len[0] + len[1] + len[2];
    if (total >= best.total_m) continue;
    Pose s = from;
    for (std::size_t i = 0; i < 3; ++i) s = advance(s, k.type[i], len[i], radius_m);
    const double heading_error = std::abs(std::remainder(s.psi - to.psi, kTwoPi));
    if (distance(s.p, to.p) > tol_m || heading_error > 1e-6) continue;
    best = {k.type, len, total};
  }
  return best;
}

// Appends the waypoints of the shortest Dubins path from `from` to `to`, excluding the start
// and ending exactly on to.p.
void append_dubins(std::vector<Point2>& out, Pose from, Pose to, double radius_m, double step_m) {
  const Dubins path = shortest_dubins(from, to, radius_m);
  if (!std::isfinite(path.total_m)) {
    // Unreachable in practice: some Dubins word always connects two poses.
    out.push_back(to.p);
    return;
  }
  Pose s = from;
  for (std::size_t i = 0; i < 3; ++i) {
    const double len = path.length_m[i];
    if (len <= kLengthEps_m) continue;
    if (path.type[i] == Seg::Straight) {
      s = advance(s, Seg::Straight, len, radius_m);
      out.push_back(s.p);
      continue;
    }
    const auto steps = static_cast<std::size_t>(std::ceil(len / step_m - 1e-9));
    const std::size_t m = std::max<std::size_t>(steps, 1);
    for (std::size_t j = 1; j <= m; ++j) {
      out.push_back(advance(s, path.type[i], len * static_cast<double>(j) / static_cast<double>(m),
                            radius_m)
                        .p);
    }
    s = advance(s, path.type[i], len, radius_m);
  }
  if (!out.empty() && distance(out.back(), to.p) <= kLengthEps_m * 1e3) {
    out.back() = to.p;
  } else {
    out.push_back(to.p);
  }
}

// ---- Sweep and cells ----------------------------------------------------------------------

// Local frame: u along the transects, v across them (to starboard of the heading).
struct Frame {
  double c = 1;
  double s = 0;
  double u(Point2 p) const { return p.north_m * c + p.east_m * s; }
  double v(Point2 p) const { return -p.north_m * s + p.east_m * c; }
  Point2 world(double u_m, double v_m) const { return {u_m * c - v_m * s, u_m * s + v_m * c}; }
};

struct Interval {
  double lo = 0;
  double hi = 0;
};

struct Row {
  double v = 0;
  Interval iv;
};

struct Cell {
  std::vector<Row> rows;  // consecutive sweep lines, increasing v
};

struct UV {
  double u = 0;
  double v = 0;
};

std::vector<Interval> clip_line(std::span<const UV> poly, double v, std::vector<double>& xs) {
  xs.clear();
  const std::size_t n = poly.size();
  for (std::size_t i = 0; i < n; ++i) {
    const UV a = poly[i];
    const UV b = poly[(i + 1) % n];
    // Half-open in v so that a line through a vertex counts it once.
    if ((a.v <= v && v < b.v) || (b.v <= v && v < a.v)) {
      xs.push_back(a.u + (v - a.v) * (b.u - a.u) / (b.v - a.v));
    }
  }
  std::sort(xs.begin(), xs.end());
  std::vector<Interval> out;
  for (std::size_t i = 0; i + 1 < xs.size(); i += 2) {
    if (xs[i + 1] - xs[i] > kLengthEps_m) out.push_back({xs[i], xs[i + 1]});
  }
  return out;
}

bool overlaps(Interval a, Interval b) {
  return a.lo < b.hi - kLengthEps_m && b.lo < a.hi - kLengthEps_m;
}

// Boustrophedon decomposition: an interval continues the cell of the interval below it only when
// each overlaps exactly one interval of the other line; any split or merge starts new cells.
std::vector<Cell> decompose(const std::vector<std::vector<Interval>>& lines, const std::vector<double>& vs) {
  std::vector<Cell> cells;
  std::vector<std::size_t> prev_cell;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const auto& cur = lines[k];
    std::vector<std::size_t> cur_cell(cur.size());
    const std::vector<Interval> empty;
    const auto& prev = k > 0 ? lines[k - 1] : empty;
    std::vector<std::size_t> down(prev.size(), 0);
    std::vector<std::size_t> up(cur.size(), 0);
    std::vector<std::size_t> link(cur.size(), 0);
    for (std::size_t i = 0; i < prev.size(); ++i) {
      for (std::size_t j = 0; j < cur.size(); ++j) {
        if (overlaps(prev[i], cur[j])) {
          ++down[i];
          ++up[j];
          link[j] = i;
        }
      }
    }
    for (std::size_t j = 0; j < cur.size(); ++j) {
      if (up[j] == 1 && down[link[j]] == 1) {
        cur_cell[j] = prev_cell[link[j]];
      } else {
        cur_cell[j] = cells.size();
        cells.emplace_back();
      }
      cells[cur_cell[j]].rows.push_back({vs[k], cur[j]});
    }
    prev_cell = std::move(cur_cell);
  }
  return cells;
}

// One way to fly a cell: bit 0 = start at its last row (sweep towards −v), bit 1 = start the first
// transect at the row's hi end (fly towards −u).
struct CellVisit {
  std::size_t cell = 0;
  unsigned option = 0;
};

// The four corners of a cell (transect ends where a cell can be entered or left), numbered
// first-row lo, first-row hi, last-row lo, last-row hi.
Point2 cell_corner(const Cell& cell, unsigned corner, const Frame& f) {
  const Row& row = corner < 2 ? cell.rows.front() : cell.rows.back();
  return f.world((corner & 1U) != 0 ? row.iv.hi : row.iv.lo, row.v);
}

unsigned entry_corner(unsigned option) { return ((option & 1U) != 0 ? 2U : 0U) + ((option & 2U) != 0 ? 1U : 0U); }

unsigned exit_corner(const Cell& cell, unsigned option) {
  const bool reverse = (option & 1U) != 0;
  const bool from_hi = (option & 2U) != 0;
  // Odd row counts end flying the same way they started, so at the opposite end.
  const bool last_starts_hi = (cell.rows.size() % 2 == 1) ? from_hi : !from_hi;
  return (reverse ? 0U : 2U) + (last_starts_hi ? 0U : 1U);
}

bool properly_cross(Point2 a, Point2 b, Point2 c, Point2 d) {
  return orientation(a, b, c) * orientation(a, b, d) < 0 && orientation(c, d, a) * orientation(c, d, b) < 0;
}

bool inside_or_on(Point2 p, std::span<const Point2> polygon) {
  return point_in_polygon(p, polygon) || polygon_distance_m(p, polygon) <= kLengthEps_m;
}

// Whether segment a-b stays inside the closed polygon: it crosses no edge, and each piece
// between the vertices it touches has its midpoint inside (catches passing a reflex vertex).
bool segment_inside(Point2 a, Point2 b, std::span<const Point2> polygon) {
  const std::size_t n = polygon.size();
  std::vector<double> ts{0.0, 1.0};
  const Point2 ab = b - a;
  const double len2 = dot(ab, ab);
  if (len2 <= kLengthEps_m * kLengthEps_m) return true;
  for (std::size_t i = 0; i < n; ++i) {
    if (properly_cross(a, b, polygon[i], polygon[(i + 1) % n])) return false;
    if (distance_to_segment(polygon[i], a, b) <= kLengthEps_m) ts.push_back(dot(polygon[i] - a, ab) / len2);
  }
  std::sort(ts.begin(), ts.end());
  for (std::size_t i = 1; i < ts.size(); ++i) {
    if (ts[i] - ts[i - 1] <= 1e-9) continue;
    if (!inside_or_on(a + (0.5 * (ts[i - 1] + ts[i])) * ab, polygon)) return false;
  }
  return true;
}

// Shortest routes inside the polygon between cell corners, through polygon vertices (visibility
// graph, Floyd–Warshall). Transits follow them, so they go around a notch rather than across.
class Router {
 public:
  // Above this many nodes the O(N³) search is skipped and transits go straight.
  static constexpr std::size_t kMaxNodes = 240;

  Router(std::span<const Point2> polygon, const std::vector<Cell>& cells, const Frame& f) {
    for (const Cell& c : cells) {
      for (unsigned k = 0; k < 4; ++k) nodes_.push_back(cell_corner(c, k, f));
    }
    corners_ = nodes_.size();
    if (cells.size() < 2 || corners_ + polygon.size() > kMaxNodes) return;
    nodes_.insert(nodes_.end(), polygon.begin(), polygon.end());
    const std::size_t n = nodes_.size();
    constexpr double kInf = std::numeric_limits<double>::infinity();
    dist_.assign(n * n, kInf);
    next_.assign(n * n, n);
    for (std::size_t i = 0; i < n; ++i) {
      dist_[i * n + i] = 0;
      next_[i * n + i] = i;
      for (std::size_t j = i + 1; j < n; ++j) {
        if (!segment_inside(nodes_[i], nodes_[j], polygon)) continue;
        dist_[i * n + j] = dist_[j * n + i] = distance(nodes_[i], nodes_[j]);
        next_[i * n + j] = j;
        next_[j * n + i] = i;
      }
    }
    for (std::size_t k = 0; k < n; ++k) {
      for (std::size_t i = 0; i < n; ++i) {
        const double dik = dist_[i * n + k];
        if (dik == kInf) continue;
        for (std::size_t j = 0; j < n; ++j) {
          if (dik + dist_[k * n + j] < dist_[i * n + j]) {
            dist_[i * n + j] = dik + dist_[k * n + j];
            next_[i * n + j] = next_[i * n + k];
          }
        }
      }
    }
    routed_ = true;
  }

  static std::size_t node(std::size_t cell, unsigned corner) { return 4 * cell + corner; }
  bool routed() const noexcept { return routed_; }
  Point2 point(std::size_t node) const { return nodes_[node]; }

  double distance_m(std::size_t from, std::size_t to) const {
    if (routed_ && std::isfinite(dist_[from * nodes_.size() + to])) return dist_[from * nodes_.size() + to];
    return distance(nodes_[from], nodes_[to]);
  }

  // Corner points and polygon vertices from `from` to `to`, both included.
  std::vector<Point2> route(std::size_t from, std::size_t to) const {
    const std::size_t n = nodes_.size();
    if (!routed_ || next_[from * n + to] == n) return {nodes_[from], nodes_[to]};
    std::vector<Point2> out{nodes_[from]};
    for (std::size_t i = from; i != to;) {
      i = next_[i * n + to];
      out.push_back(nodes_[i]);
    }
    return out;
  }

 private:
  std::vector<Point2> nodes_;
  std::size_t corners_ = 0;
  std::vector<double> dist_;
  std::vector<std::size_t> next_;
  bool routed_ = false;
};

// Greedy nearest-entry order from a given first visit; returns the order and its transit cost.
// Above this many cells (transits then go straight: the router has no graph) the nearest next
// cell is found through a grid of the corners instead of by scanning every cell: a narrow area
// slanting across the lines is a cell per line, thousands of them.
constexpr std::size_t kMinCellsForGridSearch = 256;

// Nearest-neighbour order as greedy_order's, for straight transits, through a grid of the
// corners (math::PointGrid).
std::vector<CellVisit> greedy_order_grid(const std::vector<Cell>& cells, const Router& router, CellVisit first,
                                         double& transit_m) {
  std::vector<math::PointGrid::Point> corners(4 * cells.size());
  for (std::size_t i = 0; i < corners.size(); ++i) corners[i] = {router.point(i).north_m, router.point(i).east_m};
  math::PointGrid grid(corners);
  auto visit = [&](std::size_t cell) {
    for (unsigned k = 0; k < 4; ++k) grid.remove(Router::node(cell, k));
  };
  visit(first.cell);
  std::vector<CellVisit> order{first};
  transit_m = 0;
  std::size_t at = Router::node(first.cell, exit_corner(cells[first.cell], first.option));
  for (std::size_t n = 1; n < cells.size(); ++n) {
    const Point2 from = router.point(at);
    const std::size_t best = *grid.nearest({from.north_m, from.east_m});
    const std::size_t cell = best / 4;
    const auto corner = static_cast<unsigned>(best % 4);
    const CellVisit next{cell, ((corner & 2U) != 0 ? 1U : 0U) + ((corner & 1U) != 0 ? 2U : 0U)};  // entry_corner⁻¹
    visit(cell);
    transit_m += distance(from, router.point(best));
    at = Router::node(cell, exit_corner(cells[cell], next.option));
    order.push_back(next);
  }
  return order;
}

std::vector<CellVisit> greedy_order(const std::vector<Cell>& cells, const Router& router, CellVisit first,
                                    double& transit_m) {
  if (cells.size() >= kMinCellsForGridSearch && !router.routed()) return greedy_order_grid(cells, router, first, transit_m);
  std::vector<CellVisit> order{first};
  std::vector<bool> done(cells.size(), false);
  done[first.cell] = true;
  transit_m = 0;
  std::size_t at = Router::node(first.cell, exit_corner(cells[first.cell], first.option));
  for (std::size_t n = 1; n < cells.size(); ++n) {
    CellVisit best;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < cells.size(); ++c) {
      if (done[c]) continue;
      for (unsigned o = 0; o < 4; ++o) {
        const double d = router.distance_m(at, Router::node(c, entry_corner(o)));
        if (d < best_d - kLengthEps_m) {
          best_d = d;
          best = {c, o};
        }
      }
    }
    done[best.cell] = true;
    transit_m += best_d;
    at = Router::node(best.cell, exit_corner(cells[best.cell], best.option));
    order.push_back(best);
  }
  return order;
}

std::vector<CellVisit> choose_order(const std::vector<Cell>& cells, const Frame& f, const Router& router,
                                    std::optional<Point2> start_near, Point2 first_vertex) {
  const Point2 anchor = start_near.value_or(first_vertex);
  auto approach = [&](CellVisit s) { return distance(anchor, cell_corner(cells[s.cell], entry_corner(s.option), f)); };
  std::vector<CellVisit> starts;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    for (unsigned o = 0; o < 4; ++o) starts.push_back({c, o});
  }
  if (cells.size() > kMaxCellsForFullOrderSearch) {
    starts = {*std::min_element(starts.begin(), starts.end(),
                                [&](CellVisit x, CellVisit y) { return approach(x) < approach(y); })};
  }
  std::vector<CellVisit> best;
  double best_cost = std::numeric_limits<double>::infinity();
  double best_tie = std::numeric_limits<double>::infinity();
  for (const CellVisit s : starts) {
    double transit = 0;
    auto order = greedy_order(cells, router, s, transit);
    // With a start point the approach is part of the cost; without one it only breaks ties.
    const double tie = approach(s);
    const double cost = start_near ? transit + tie : transit;
    if (cost < best_cost - 1e-6 || (cost <= best_cost + 1e-6 && tie < best_tie - 1e-9)) {
      best_cost = cost;
      best_tie = tie;
      best = std::move(order);
    }
  }
  return best;
}

double outside_distance(Point2 p, std::span<const Point2> polygon) {
  return point_in_polygon(p, polygon) ? 0.0 : polygon_distance_m(p, polygon);
}

// Polygon after dropping repeated consecutive vertices and a closing copy of the first one;
// `index` keeps each kept vertex's position in the input for messages.
struct CleanPolygon {
  std::vector<Point2> pts;
  std::vector<std::size_t> index;
};

CleanPolygon clean(std::span<const Point2> polygon) {
  CleanPolygon out;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    if (!out.pts.empty() && distance(out.pts.back(), polygon[i]) <= kLengthEps_m) continue;
    out.pts.push_back(polygon[i]);
    out.index.push_back(i);
  }
  while (out.pts.size() > 1 && distance(out.pts.back(), out.pts.front()) <= kLengthEps_m) {
    out.pts.pop_back();
    out.index.pop_back();
  }
  return out;
}

bool all_collinear(std::span<const Point2> pts) {
  std::size_t far = 0;
  for (std::size_t i = 1; i < pts.size(); ++i) {
    if (distance(pts[i], pts[0]) > distance(pts[far], pts[0])) far = i;
  }
  const double extent = distance(pts[far], pts[0]);
  if (extent <= kLengthEps_m) return true;
  const Point2 dir = (1.0 / extent) * (pts[far] - pts[0]);
  const double tol = std::max(kLengthEps_m, 1e-9 * extent);
  return std::all_of(pts.begin(), pts.end(),
                     [&](Point2 p) { return std::abs(cross(dir, p - pts[0])) <= tol; });
}

}  // namespace

double polygon_signed_area_m2(std::span<const Point2> polygon) {
  double twice = 0;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) twice += cross(polygon[i], polygon[(i + 1) % n]);
  return 0.5 * twice;
}

double polygon_area_m2(std::span<const Point2> polygon) { return std::abs(polygon_signed_area_m2(polygon)); }

std::vector<std::pair<std::size_t, std::size_t>> polygon_crossings(std::span<const Point2> polygon) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  const std::size_t n = polygon.size();
  if (n < 3) return out;
  auto p = [&](std::size_t i) { return polygon[i % n]; };
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const Point2 a = p(i), b = p(i + 1), c = p(j), d = p(j + 1);
      if (j == i + 1) {
        // Neighbours share b = c; they only collide by folding back along each other.
        if (orientation(a, b, d) == 0 && dot(a - b, d - b) > 0.0) out.emplace_back(i, j);
      } else if (i == 0 && j == n - 1) {
        // Neighbours share a = d.
        if (orientation(c, a, b) == 0 && dot(c - a, b - a) > 0.0) out.emplace_back(i, j);
      } else if (segments_touch(a, b, c, d)) {
        out.emplace_back(i, j);
      }
    }
  }
  return out;
}

bool polygon_self_intersects(std::span<const Point2> polygon) { return !polygon_crossings(polygon).empty(); }

bool point_in_polygon(Point2 p, std::span<const Point2> polygon) {
  bool inside = false;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Point2 a = polygon[i];
    const Point2 b = polygon[j];
    if ((a.east_m > p.east_m) != (b.east_m > p.east_m)) {
      const double north_at = a.north_m + (p.east_m - a.east_m) * (b.north_m - a.north_m) / (b.east_m - a.east_m);
      if (p.north_m < north_at) inside = !inside;
    }
  }
  return inside;
}

double polygon_distance_m(Point2 p, std::span<const Point2> polygon) {
  double best = std::numeric_limits<double>::infinity();
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    best = std::min(best, squared_distance_to_segment(p, polygon[i], polygon[(i + 1) % n]));
  }
  return std::sqrt(best);
}

SurveyResult plan_survey(std::span<const Point2> polygon, const SurveyOptions& options) {
  SurveyResult result;
  auto fail = [&](SurveyError e, std::string message) {
    result.errors.push_back(e);
    result.messages.push_back(std::move(message));
  };

  const double spacing = options.spacing_m;
  const double radius = options.min_turn_radius_m;
  const double step = options.turn_step_m;
  const bool spacing_ok = std::isfinite(spacing) && spacing > 0.0;
  if (!spacing_ok) fail(SurveyError::NonPositiveSpacing, "spacing " + fmt(spacing) + " m must be a positive number");
  if (options.heading_rad && !std::isfinite(*options.heading_rad)) {
    fail(SurveyError::InvalidOptions, "heading " + fmt(*options.heading_rad) + " rad is not a finite number");
  }
  if (!(std::isfinite(radius) && radius > 0.0)) {
    fail(SurveyError::InvalidOptions, "minimum turn radius " + fmt(radius) + " m must be a positive number");
  } else if (!(std::isfinite(step) && step >= 1e-3 * radius)) {
    fail(SurveyError::InvalidOptions, "turn step " + fmt(step) + " m must be at least 1/1000 of the turn radius (" +
                                          fmt(1e-3 * radius) + " m)");
  }

  bool finite = true;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    if (!std::isfinite(polygon[i].north_m) || !std::isfinite(polygon[i].east_m)) {
      finite = false;
      fail(SurveyError::NonFiniteVertex, "vertex " + std::to_string(i) + " is not finite (north " +
                                             fmt(polygon[i].north_m) + " m, east " + fmt(polygon[i].east_m) + " m)");
    }
  }
  if (!finite) return result;

  const CleanPolygon poly = clean(polygon);
  const std::size_t n = poly.pts.size();
  bool geometry_ok = false;
  if (n < 3) {
    std::string msg = "area has " + std::to_string(polygon.size()) + " vertices";
    if (n != polygon.size()) msg += " (" + std::to_string(n) + " distinct)";
    fail(SurveyError::TooFewVertices, msg + ", needs at least 3");
  } else if (all_collinear(poly.pts)) {
    fail(SurveyError::ZeroArea, "area is 0 m²: its " + std::to_string(n) + " vertices lie on one line");
  } else if (const auto crossings = polygon_crossings(poly.pts); !crossings.empty()) {
    std::string msg;
    const std::size_t shown = std::min<std::size_t>(crossings.size(), 5);
    for (std::size_t k = 0; k < shown; ++k) {
      if (k > 0) msg += ", ";
      msg += "edges " + std::to_string(poly.index[crossings[k].first]) + " and " +
             std::to_string(poly.index[crossings[k].second]) + " cross";
    }
    if (crossings.size() > shown) msg += " (and " + std::to_string(crossings.size() - shown) + " more crossings)";
    fail(SurveyError::SelfIntersecting, "area is self-intersecting: " + msg);
  } else {
    geometry_ok = true;
  }
  if (!geometry_ok || !result.errors.empty()) return result;

  double heading = 0;
  if (options.heading_rad) {
    heading = std::remainder(*options.heading_rad, kTwoPi);
  } else {
    double longest = -1;
    for (std::size_t i = 0; i < n; ++i) {
      const Point2 e = poly.pts[(i + 1) % n] - poly.pts[i];
      if (norm(e) > longest + kLengthEps_m) {
        longest = norm(e);
        heading = std::atan2(e.east_m, e.north_m);
      }
    }
  }
  const Frame frame{std::cos(heading), std::sin(heading)};
  std::vector<UV> local(n);
  double v_min = std::numeric_limits<double>::infinity();
  double v_max = -v_min;
  for (std::size_t i = 0; i < n; ++i) {
    local[i] = {frame.u(poly.pts[i]), frame.v(poly.pts[i])};
    v_min = std::min(v_min, local[i].v);
    v_max = std::max(v_max, local[i].v);
  }
  const double width = v_max - v_min;
  if (spacing > width * (1.0 + 1e-12)) {
    fail(SurveyError::SpacingLargerThanArea, "spacing " + fmt(spacing) + " m is larger than the area's " + fmt(width) +
                                                 " m width across the transects (heading " +
                                                 fmt(heading * 180.0 / kPi) + "°)");
    return result;
  }
  const double lines_exact = std::ceil(width / spacing - 1e-9);
  if (lines_exact > static_cast<double>(kMaxTransects)) {
    fail(SurveyError::TooManyTransects, "spacing " + fmt(spacing) + " m across the area's " + fmt(width) +
                                            " m width gives " + fmt(lines_exact) + " transects, more than " +
                                            std::to_string(kMaxTransects));
    return result;
  }
  const std::size_t line_count = std::max<std::size_t>(1, static_cast<std::size_t>(lines_exact));

  // Centre the grid: equal margins (≤ spacing/2) on both sides keep the spacing exact.
  const double margin = 0.5 * (width - static_cast<double>(line_count - 1) * spacing);
  std::vector<std::vector<Interval>> lines(line_count);
  std::vector<double> vs(line_count);
  std::vector<double> scratch;
  for (std::size_t k = 0; k < line_count; ++k) {
    vs[k] = v_min + margin + static_cast<double>(k) * spacing;
    lines[k] = clip_line(local, vs[k], scratch);
  }
  const std::vector<Cell> cells = decompose(lines, vs);
  if (cells.empty()) {
    fail(SurveyError::SpacingLargerThanArea, "no transect of spacing " + fmt(spacing) + " m fits inside the area");
    return result;
  }
  const Router router(poly.pts, cells, frame);
  const auto order = choose_order(cells, frame, router, options.start_near, poly.pts.front());

  SurveyPath path;
  path.heading_rad = heading;
  path.cell_count = cells.size();
  std::optional<Pose> at;
  std::vector<std::pair<std::size_t, std::size_t>> joins;
  for (std::size_t ci = 0; ci < order.size(); ++ci) {
    const Cell& cell = cells[order[ci].cell];
    const bool reverse = (order[ci].option & 1U) != 0;
    bool towards_hi = (order[ci].option & 2U) == 0;
    for (std::size_t r = 0; r < cell.rows.size(); ++r) {
      const Row& row = reverse ? cell.rows[cell.rows.size() - 1 - r] : cell.rows[r];
      const Point2 start = frame.world(towards_hi ? row.iv.lo : row.iv.hi, row.v);
      const Point2 end = frame.world(towards_hi ? row.iv.hi : row.iv.lo, row.v);
      const double psi = towards_hi ? heading : heading + kPi;
      if (at && r == 0) {
        const std::size_t from = path.waypoints.size() - 1;
        const auto route = router.route(Router::node(order[ci - 1].cell, exit_corner(cells[order[ci - 1].cell],
                                                                                      order[ci - 1].option)),
                                        Router::node(order[ci].cell, entry_corner(order[ci].option)));
        // Pass each intermediate vertex along the bisector of its two legs, so the corner is
        // rounded evenly on both sides.
        Pose leg = *at;
        for (std::size_t k = 1; k + 1 < route.size(); ++k) {
          const Point2 in = route[k] - route[k - 1];
          const Point2 out = route[k + 1] - route[k];
          const Point2 bis = (1.0 / std::max(norm(in), kLengthEps_m)) * in + (1.0 / std::max(norm(out), kLengthEps_m)) * out;
          const Pose via{route[k], std::atan2(bis.east_m, bis.north_m)};
          append_dubins(path.waypoints, leg, via, radius, step);
          leg = via;
        }
        append_dubins(path.waypoints, leg, {start, psi}, radius, step);
        joins.emplace_back(from, path.waypoints.size() - 1);
        path.transits.push_back(joins.back());
      } else if (at) {
        const std::size_t from = path.waypoints.size() - 1;
        append_dubins(path.waypoints, *at, {start, psi}, radius, step);
        joins.emplace_back(from, path.waypoints.size() - 1);
      } else {
        path.waypoints.push_back(start);
      }
      const std::size_t first = path.waypoints.size() - 1;
      path.waypoints.push_back(end);
      path.transects.emplace_back(first, first + 1);
      path.covered_area_m2 += (row.iv.hi - row.iv.lo) * spacing;
      at = Pose{end, psi};
      towards_hi = !towards_hi;
    }
  }
  for (std::size_t i = 1; i < path.waypoints.size(); ++i) {
    path.length_m += distance(path.waypoints[i - 1], path.waypoints[i]);
  }
  // Transects are inside by construction; only the joins can leave the polygon.
  for (const auto& [first, last] : joins) {
    for (std::size_t i = first; i < last; ++i) {
      const Point2 a = path.waypoints[i];
      const Point2 b = path.waypoints[i + 1];
      const auto samples = static_cast<std::size_t>(std::ceil(distance(a, b) / step));
      for (std::size_t k = 1; k <= std::max<std::size_t>(samples, 1); ++k) {
        const double t = static_cast<double>(k) / static_cast<double>(std::max<std::size_t>(samples, 1));
        path.max_outside_m = std::max(path.max_outside_m, outside_distance(a + t * (b - a), poly.pts));
      }
    }
  }
  result.path = std::move(path);
  return result;
}

}  // namespace gannet::missions
