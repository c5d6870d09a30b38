#include "gannet/engine/invariants.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "gannet/engine/pnml.hpp"
#include "test_nets.hpp"

namespace gannet::engine {
namespace {

// y^T C = 0: the weighted token sum is unchanged by every transition.
bool is_invariant(const Net& net, const PInvariant& inv) {
  std::vector<std::int64_t> y(net.place_count(), 0);
  for (const auto& [p, w] : inv.weights) y[p] = static_cast<std::int64_t>(w);
  for (const Transition& t : net.transitions()) {
    std::int64_t change = 0;
    for (const Arc& a : t.inputs) change -= y[a.place] * static_cast<std::int64_t>(a.weight);
    for (const Arc& a : t.outputs) change += y[a.place] * static_cast<std::int64_t>(a.weight);
    if (change != 0) return false;
  }
  return true;
}

TEST(Invariants, MutexHasOneInvariantPerProcessAndOneForTheLock) {
  // Two processes idle <-> critical sharing a lock.
  NetBuilder b("mutex");
  const PlaceId lock = b.add_place("lock", 1);
  std::vector<PlaceId> idle, crit;
  for (int i = 0; i < 2; ++i) {
    idle.push_back(b.add_place("idle" + std::to_string(i), 1));
    crit.push_back(b.add_place("crit" + std::to_string(i)));
    const TransitionId enter = b.add_transition("enter" + std::to_string(i));
    b.add_input(enter, idle.back());
    b.add_input(enter, lock);
    b.add_output(enter, crit.back());
    const TransitionId leave = b.add_transition("leave" + std::to_string(i));
    b.add_input(leave, crit.back());
    b.add_output(leave, idle.back());
    b.add_output(leave, lock);
  }
  const Net net = b.build();
  const InvariantAnalysis inv = compute_p_invariants(net);
  EXPECT_TRUE(inv.complete);
  ASSERT_EQ(inv.invariants.size(), 3u);
  for (const auto& i : inv.invariants) {
    EXPECT_TRUE(is_invariant(net, i));
    EXPECT_EQ(i.value, 1u);
  }
  // lock + crit0 + crit1 = 1 is one of them.
  bool found = false;
  for (const auto& i : inv.invariants)
    found |= i.weights == std::vector<std::pair<PlaceId, std::uint64_t>>{{lock, 1}, {crit[0], 1}, {crit[1], 1}};
  EXPECT_TRUE(found);
  EXPECT_TRUE(inv.covers_all());
  for (PlaceId p = 0; p < net.place_count(); ++p) EXPECT_EQ(inv.bounds[p], std::optional<Tokens>(1));
}

TEST(Invariants, WeightedArcsGiveWeightedInvariants) {
  // 2 a -> b : the invariant is a + 2b.
  NetBuilder b;
  const PlaceId a = b.add_place("a", 4), bb = b.add_place("b");
  const TransitionId t = b.add_transition("t");
  b.add_input(t, a, 2);
  b.add_output(t, bb, 1);
  const TransitionId u = b.add_transition("u");
  b.add_input(u, bb, 1);
  b.add_output(u, a, 2);
  const Net net = b.build();
  const InvariantAnalysis inv = compute_p_invariants(net);
  ASSERT_EQ(inv.invariants.size(), 1u);
  EXPECT_EQ(inv.invariants[0].weights, (std::vector<std::pair<PlaceId, std::uint64_t>>{{a, 1}, {bb, 2}}));
  EXPECT_EQ(inv.invariants[0].value, 4u);
  EXPECT_EQ(inv.bounds[a], std::optional<Tokens>(4));
  EXPECT_EQ(inv.bounds[bb], std::optional<Tokens>(2));
}

TEST(Invariants, PlaceOnNoInvariantHasNoBound) {
  NetBuilder b;
  const PlaceId src = b.add_place("src", 1), sink = b.add_place("sink");
  const TransitionId t = b.add_transition("t");
  b.add_input(t, src);
  b.add_output(t, src);
  b.add_output(t, sink);
  const InvariantAnalysis inv = compute_p_invariants(b.build());
  EXPECT_EQ(inv.bounds[sink], std::nullopt);
  EXPECT_EQ(inv.bounds[src], std::optional<Tokens>(1));
  EXPECT_FALSE(inv.covers_all());
}

TEST(Invariants, GeneratorsAreInvariantsWithMinimalSupportOnRandomNets) {
  for (std::uint32_t seed = 1; seed <= 200; ++seed) {
    const Net net = testing::random_net(seed, 7, 6);
    const InvariantAnalysis inv = compute_p_invariants(net);
    ASSERT_TRUE(inv.complete) << seed;
    for (const auto& i : inv.invariants) {
      EXPECT_TRUE(is_invariant(net, i)) << "seed " << seed;
      for (const auto& j : inv.invariants) {
        if (&i == &j) continue;
        // No support strictly contains another's.
        bool subset = std::all_of(j.weights.begin(), j.weights.end(), [&](const auto& e) {
          return std::any_of(i.weights.begin(), i.weights.end(), [&](const auto& f) { return f.first == e.first; });
        });
        EXPECT_FALSE(subset) << "seed " << seed;
      }
    }
  }
}

TEST(Invariants, RowLimitMarksResultIncompleteButBoundsStaySound) {
  const Net net = read_pnml_file(std::filesystem::path(GANNET_SHARED_DIR) / "mcc/models/Philosophers-PT-000010.pnml");
  const InvariantAnalysis full = compute_p_invariants(net);
  EXPECT_TRUE(full.complete);
  const InvariantAnalysis cut = compute_p_invariants(net, 5);
  EXPECT_FALSE(cut.complete);
  for (PlaceId p = 0; p < net.place_count(); ++p) {
    if (cut.bounds[p] && full.bounds[p]) {
      EXPECT_GE(*cut.bounds[p], *full.bounds[p]);
    }
  }
}

TEST(CheckPInvariant, AcceptsTheLockAndCriticalSectionsOfAMutex) {
  NetBuilder b("mutex");
  const PlaceId lock = b.add_place("lock", 1);
  std::vector<std::pair<PlaceId, std::uint64_t>> y{{lock, 1}};
  for (int i = 0; i < 3; ++i) {
    const PlaceId idle = b.add_place("idle" + std::to_string(i), 1), crit = b.add_place("crit" + std::to_string(i));
    const TransitionId enter = b.add_transition("enter" + std::to_string(i));
    b.add_input(enter, idle);
    b.add_input(enter, lock);
    b.add_output(enter, crit);
    b.add_read(enter, idle);  // read and inhibitor arcs move nothing
    const TransitionId leave = b.add_transition("leave" + std::to_string(i));
    b.add_input(leave, crit);
    b.add_output(leave, idle);
    b.add_output(leave, lock);
    b.add_inhibitor(leave, lock, 2);
    y.emplace_back(crit, 1);
  }
  const Net net = b.build();
  const InvariantCheck ok = check_p_invariant(net, y);
  EXPECT_TRUE(ok.invariant);
  EXPECT_EQ(ok.value, 1u);
  EXPECT_EQ(ok.violated_by, std::nullopt);

  // Without one critical section the lock count changes when that process enters.
  y.pop_back();
  const InvariantCheck bad = check_p_invariant(net, y);
  EXPECT_FALSE(bad.invariant);
  ASSERT_TRUE(bad.violated_by.has_value());
  EXPECT_EQ(net.transition(*bad.violated_by).id, "enter2");
}

TEST(CheckPInvariant, IsExactForWeightsNear2To64) {
  // 2^63 * 2 wraps to 0 in 64-bit arithmetic; the check must still see the change.
  NetBuilder b("wide");
  const PlaceId p = b.add_place("p", 1), q = b.add_place("q");
  const TransitionId t = b.add_transition("t");
  b.add_input(t, p);
  b.add_output(t, q, 2);
  const Net net = b.build();
  const std::uint64_t big = std::uint64_t{1} << 63;
  const std::vector<std::pair<PlaceId, std::uint64_t>> y{{p, 0}, {q, big}};
  EXPECT_FALSE(check_p_invariant(net, y).invariant);
  const std::vector<std::pair<PlaceId, std::uint64_t>> z{{p, big}, {q, big / 2}};
  const InvariantCheck c = check_p_invariant(net, z);
  EXPECT_TRUE(c.invariant);
  EXPECT_EQ(c.value, big);
}

TEST(CheckPInvariant, AgreesWithTheFarkasInvariantsAndADenseCheckOnRandomNets) {
  std::mt19937 rng(7);
  int invariants = 0, refuted = 0;
  for (std::uint32_t seed = 1; seed <= 200; ++seed) {
    const Net net = testing::random_net(seed, 6, 6);
    for (const PInvariant& inv : compute_p_invariants(net).invariants) {
      const InvariantCheck c = check_p_invariant(net, inv.weights);
      EXPECT_TRUE(c.invariant) << "seed " << seed;
      EXPECT_EQ(c.value, inv.value) << "seed " << seed;
      ++invariants;
    }
    // Random small vectors against the dense definition above.
    for (int k = 0; k < 10; ++k) {
      PInvariant guess;
      for (PlaceId p = 0; p < net.place_count(); ++p)
        if (const auto w = rng() % 3; w != 0) guess.weights.emplace_back(p, w);
      const bool dense = is_invariant(net, guess);
      EXPECT_EQ(check_p_invariant(net, guess.weights).invariant, dense) << "seed " << seed;
      refuted += dense ? 0 : 1;
    }
  }
  EXPECT_GT(invariants, 50);
  EXPECT_GT(refuted, 1000);
}

}  // namespace
}  // namespace gannet::engine
