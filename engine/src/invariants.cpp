#include "gannet/engine/invariants.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace gannet::engine {

// 128-bit intermediates for exact overflow checks (GCC/Clang extension).
__extension__ using Int128 = __int128;
__extension__ using UInt128 = unsigned __int128;

bool InvariantAnalysis::covers_all() const noexcept {
  return std::all_of(bounds.begin(), bounds.end(), [](const auto& b) { return b.has_value(); });
}

namespace {

using Coef = std::int64_t;
using Sparse = std::vector<std::pair<std::uint32_t, Coef>>;  // sorted by index, no zeros

struct Row {
  Sparse c;  // remaining incidence combination, over transitions
  Sparse y;  // invariant weights, over places (all positive)
  bool alive = true;
};

Coef find(const Sparse& v, std::uint32_t index) {
  auto it = std::lower_bound(v.begin(), v.end(), index,
                             [](const auto& e, std::uint32_t i) { return e.first < i; });
  return (it != v.end() && it->first == index) ? it->second : 0;
}

// a*x + b*y, exactly; false on overflow.
bool combine(const Sparse& x, Coef a, const Sparse& y, Coef b, Sparse& out) {
  out.clear();
  std::size_t i = 0, j = 0;
  while (i < x.size() || j < y.size()) {
    std::uint32_t idx;
    Int128 v = 0;
    if (j == y.size() || (i < x.size() && x[i].first < y[j].first)) {
      idx = x[i].first;
      v = static_cast<Int128>(a) * x[i++].second;
    } else if (i == x.size() || y[j].first < x[i].first) {
      idx = y[j].first;
      v = static_cast<Int128>(b) * y[j++].second;
    } else {
      idx = x[i].first;
      v = static_cast<Int128>(a) * x[i++].second + static_cast<Int128>(b) * y[j++].second;
    }
    if (v == 0) continue;
    if (v > std::numeric_limits<Coef>::max() || v < std::numeric_limits<Coef>::min()) return false;
    out.emplace_back(idx, static_cast<Coef>(v));
  }
  return true;
}

Coef gcd_of(const Sparse& a, Coef g) {
  for (const auto& [i, v] : a) g = std::gcd(g, v < 0 ? -v : v);
  return g;
}

bool support_subset(const Sparse& small, const Sparse& big) {
  std::size_t j = 0;
  for (const auto& [i, v] : small) {
    while (j < big.size() && big[j].first < i) ++j;
    if (j == big.size() || big[j].first != i) return false;
  }
  return true;
}

}  // namespace

InvariantAnalysis compute_p_invariants(const Net& net, std::size_t max_rows) {
  const std::size_t np = net.place_count();
  const std::size_t nt = net.transition_count();
  InvariantAnalysis result;
  result.bounds.assign(np, std::nullopt);

  // Incidence rows C[p][t] = out(t,p) - in(t,p).
  std::vector<Row> rows(np);
  for (std::uint32_t p = 0; p < np; ++p) rows[p].y.emplace_back(p, 1);
  bool overflow = false;
  for (std::uint32_t t = 0; t < nt; ++t) {
    const Transition& tr = net.transition(t);
    std::vector<std::pair<PlaceId, Int128>> delta;
    for (const Arc& a : tr.inputs) delta.emplace_back(a.place, -static_cast<Int128>(a.weight));
    for (const Arc& a : tr.outputs) delta.emplace_back(a.place, static_cast<Int128>(a.weight));
    std::sort(delta.begin(), delta.end());
    for (std::size_t k = 0; k < delta.size();) {
      const PlaceId p = delta[k].first;
      Int128 sum = 0;
      for (; k < delta.size() && delta[k].first == p; ++k) sum += delta[k].second;
      if (sum == 0) continue;
      if (sum > std::numeric_limits<Coef>::max() || sum < -std::numeric_limits<Coef>::max()) {
        overflow = true;
        continue;
      }
      rows[p].c.emplace_back(t, static_cast<Coef>(sum));
    }
  }
  // Rows are never modified after creation, only killed: an index from column to the rows
  // that have a non-zero there stays exact for the live ones.
  std::vector<std::vector<std::uint32_t>> col_rows(nt);
  for (std::uint32_t r = 0; r < rows.size(); ++r)
    for (const auto& [t, v] : rows[r].c) col_rows[t].push_back(r);
  std::vector<bool> done(nt, false);
  std::size_t alive = rows.size();

  Sparse c, y;
  for (std::size_t step = 0; step < nt; ++step) {
    // Eliminate the column that creates the fewest new rows.
    std::size_t best = nt;
    std::uint64_t best_cost = std::numeric_limits<std::uint64_t>::max();
    for (std::uint32_t t = 0; t < nt; ++t) {
      if (done[t]) continue;
      std::uint64_t pos = 0, neg = 0;
      std::erase_if(col_rows[t], [&](std::uint32_t r) { return !rows[r].alive; });
      for (std::uint32_t r : col_rows[t]) (find(rows[r].c, t) > 0 ? pos : neg)++;
      const std::uint64_t cost = pos * neg;
      if (cost < best_cost) {
        best_cost = cost;
        best = t;
      }
      if (cost == 0) break;
    }
    if (best == nt) break;
    const auto t = static_cast<std::uint32_t>(best);
    done[t] = true;
    std::vector<std::uint32_t> pos, neg;
    for (std::uint32_t r : col_rows[t]) (find(rows[r].c, t) > 0 ? pos : neg).push_back(r);
    if (alive - pos.size() - neg.size() + pos.size() * neg.size() > max_rows) {
      result.complete = false;
      break;
    }
    for (std::uint32_t a : pos) {
      for (std::uint32_t b : neg) {
        const Coef ca = find(rows[a].c, t), cb = -find(rows[b].c, t);
        const Coef g0 = std::gcd(ca, cb);
        const Coef ma = cb / g0, mb = ca / g0;  // ma*ca == mb*cb: column t cancels
        if (!combine(rows[a].c, ma, rows[b].c, mb, c) || !combine(rows[a].y, ma, rows[b].y, mb, y)) {
          overflow = true;
          continue;
        }
        const Coef g = gcd_of(c, gcd_of(y, 0));
        if (g > 1) {
          for (auto& e : c) e.second /= g;
          for (auto& e : y) e.second /= g;
        }
        Row row{c, y, true};
        const auto id = static_cast<std::uint32_t>(rows.size());
        for (const auto& [col, v] : row.c) col_rows[col].push_back(id);
        rows.push_back(std::move(row));
        ++alive;
      }
    }
    for (std::uint32_t r : pos) rows[r].alive = false;
    for (std::uint32_t r : neg) rows[r].alive = false;
    alive -= pos.size() + neg.size();
  }
  if (overflow) result.complete = false;

  // Survivors with an empty remaining combination are invariants; keep minimal supports.
  std::vector<const Row*> inv;
  for (const Row& r : rows)
    if (r.alive && r.c.empty() && !r.y.empty()) inv.push_back(&r);
  std::sort(inv.begin(), inv.end(), [](const Row* a, const Row* b) {
    return a->y.size() != b->y.size() ? a->y.size() < b->y.size() : a->y < b->y;
  });
  std::vector<const Row*> minimal;
  for (const Row* r : inv) {
    bool dominated = false;
    for (const Row* m : minimal) {
      if (support_subset(m->y, r->y)) {
        dominated = true;
        break;
      }
    }
    if (!dominated) minimal.push_back(r);
  }

  const auto m0 = net.initial_marking();
  for (const Row* r : minimal) {
    PInvariant p;
    UInt128 value = 0;
    for (const auto& [place, w] : r->y) {
      p.weights.emplace_back(place, static_cast<std::uint64_t>(w));
      value += static_cast<UInt128>(w) * m0[place];
    }
    constexpr auto kMax = std::numeric_limits<std::uint64_t>::max();
    p.value = value > kMax ? kMax : static_cast<std::uint64_t>(value);
    const bool saturated = value > kMax;
    for (const auto& [place, w] : p.weights) {
      if (saturated) continue;
      const Tokens bound = p.value / w;
      auto& b = result.bounds[place];
      if (!b || bound < *b) b = bound;
    }
    result.invariants.push_back(std::move(p));
  }
  return result;
}

namespace {

/// An exact non-negative sum of 128-bit products: the low 128 bits and a carry count.
struct WideSum {
  UInt128 low = 0;
  std::uint64_t high = 0;
  void add(std::uint64_t a, std::uint64_t b) noexcept {
    const UInt128 p = static_cast<UInt128>(a) * b;  // exact: both factors below 2^64
    low += p;
    if (low < p) ++high;
  }
  friend bool operator==(const WideSum&, const WideSum&) = default;
};

}  // namespace

InvariantCheck check_p_invariant(const Net& net, std::span<const std::pair<PlaceId, std::uint64_t>> weights) {
  std::vector<std::uint64_t> y(net.place_count(), 0);
  for (const auto& [p, w] : weights) {
    if (p >= y.size()) throw std::out_of_range("check_p_invariant: no place " + std::to_string(p));
    if (y[p] > std::numeric_limits<std::uint64_t>::max() - w)
      throw std::invalid_argument("check_p_invariant: the weight of place " + std::to_string(p) + " exceeds 2^64-1");
    y[p] += w;
  }
  InvariantCheck out;
  WideSum value;
  const auto places = net.places();
  for (PlaceId p = 0; p < y.size(); ++p)
    if (y[p] != 0) value.add(y[p], places[p].initial);
  const bool fits = value.high == 0 && value.low <= std::numeric_limits<std::uint64_t>::max();
  out.value = fits ? static_cast<std::uint64_t>(value.low) : std::numeric_limits<std::uint64_t>::max();
  for (TransitionId t = 0; t < net.transition_count(); ++t) {
    const Transition& tr = net.transition(t);
    WideSum produced, consumed;
    for (const Arc& a : tr.outputs)
      if (y[a.place] != 0) produced.add(y[a.place], a.weight);
    for (const Arc& a : tr.inputs)
      if (y[a.place] != 0) consumed.add(y[a.place], a.weight);
    if (!(produced == consumed)) {
      out.violated_by = t;
      return out;
    }
  }
  out.invariant = true;
  return out;
}

}  // namespace gannet::engine
