#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>

#include "quadmatch/matching.h"
#include "test_helpers.h"

using namespace quadmatch;

namespace {

MatchingGraph::Edge edge(int u, int v, double base, double height = 0.0, bool fixed = false) {
  MatchingGraph::Edge e;
  e.u = u;
  e.v = v;
  e.lBase = base;
  e.lHeight = height;
  e.fixed = fixed;
  return e;
}

/// Exhaustive optimum (or +inf when infeasible) for small graphs.
double bruteForce(const MatchingGraph& g, double alpha) {
  const int n = int(g.ports.size());
  std::vector<std::vector<int>> incident(n);
  for (size_t e = 0; e < g.edges.size(); ++e) {
    incident[g.edges[e].u].push_back(int(e));
    incident[g.edges[e].v].push_back(int(e));
  }
  std::vector<char> matched(n, 0), chosen(g.edges.size(), 0);
  double best = INFINITY;
  auto conflictsWithChosen = [&](int e) {
    for (auto [a, b] : g.conflicts)
      if ((a == e && chosen[b]) || (b == e && chosen[a])) return true;
    return false;
  };
  double cost = 0;
  for (size_t e = 0; e < g.edges.size(); ++e)
    if (g.edges[e].fixed) {
      if (matched[g.edges[e].u] || matched[g.edges[e].v] || conflictsWithChosen(int(e))) return INFINITY;
      matched[g.edges[e].u] = matched[g.edges[e].v] = 1;
      chosen[e] = 1;
      cost += g.edgeWeight(e, alpha);
    }
  std::function<void(int)> recurse = [&](int p) {
    while (p < n && matched[p]) ++p;
    if (p == n) {
      best = std::min(best, cost);
      return;
    }
    if (g.ports[p].isVirtual) {
      matched[p] = 1;
      recurse(p + 1);
      matched[p] = 0;
    }
    for (int e : incident[p]) {
      const int q = g.edges[e].u == p ? g.edges[e].v : g.edges[e].u;
      if (matched[q] || g.edges[e].fixed || g.edges[e].forbidden || conflictsWithChosen(e)) continue;
      matched[p] = matched[q] = 1;
      chosen[e] = 1;
      cost += g.edgeWeight(size_t(e), alpha);
      recurse(p + 1);
      cost -= g.edgeWeight(size_t(e), alpha);
      chosen[e] = 0;
      matched[p] = matched[q] = 0;
    }
  };
  recurse(0);
  return best;
}

MatchingGraph randomGraph(std::mt19937& rng, int nPorts) {
  MatchingGraph g;
  std::uniform_real_distribution<double> u01(0, 1);
  for (int p = 0; p < nPorts; ++p) {
    MatchingGraph::Port port;
    port.isVirtual = u01(rng) < 0.2;
    g.ports.push_back(port);
  }
  for (int a = 0; a < nPorts; ++a)
    for (int b = a + 1; b < nPorts; ++b)
      if (u01(rng) < 0.55) g.edges.push_back(edge(a, b, std::floor(10 * u01(rng)), std::floor(4 * u01(rng))));
  if (!g.edges.empty() && u01(rng) < 0.2) g.edges[0].fixed = true;
  for (size_t a = 0; a < g.edges.size(); ++a)
    for (size_t b = a + 1; b < g.edges.size(); ++b)
      if (u01(rng) < 0.15) g.conflicts.push_back({int(a), int(b)});
  return g;
}

/// n random points in the unit square, each joined to its k nearest neighbours by makeEdge(a, b,
/// distance, rng); the generator is returned too, for what the caller draws next.
struct PlanarGraph {
  std::vector<std::array<double, 2>> pts;
  MatchingGraph graph;
  std::mt19937 rng;
};
PlanarGraph nearestNeighbourGraph(unsigned seed, int n, int k,
                                  const std::function<MatchingGraph::Edge(int, int, double, std::mt19937&)>& makeEdge) {
  PlanarGraph planar{{}, {}, std::mt19937(seed)};
  std::uniform_real_distribution<double> u01(0, 1);
  planar.pts.resize(n);
  for (auto& p : planar.pts) p = {u01(planar.rng), u01(planar.rng)};
  planar.graph.ports.resize(n);
  const auto& pts = planar.pts;
  for (int a = 0; a < n; ++a) {
    std::vector<std::pair<double, int>> near;
    for (int b = 0; b < n; ++b)
      if (b != a) near.push_back({std::hypot(pts[a][0] - pts[b][0], pts[a][1] - pts[b][1]), b});
    std::sort(near.begin(), near.end());
    for (int j = 0; j < k; ++j)
      if (a < near[j].second) planar.graph.edges.push_back(makeEdge(a, near[j].second, near[j].first, planar.rng));
  }
  return planar;
}

/// A random geometric instance: edges to the 6 nearest neighbours (weight 100 x length), crossing
/// edges conflict.
MatchingGraph geometricGraph(unsigned seed, int n) {
  PlanarGraph planar = nearestNeighbourGraph(seed, n, 6, [](int a, int b, double d, std::mt19937&) {
    return edge(a, b, d * 100);
  });
  const auto& pts = planar.pts;
  MatchingGraph& g = planar.graph;
  auto cross = [&](const MatchingGraph::Edge& e, const MatchingGraph::Edge& f) {
    auto orient = [&](int a, int b, int c) {
      return (pts[b][0] - pts[a][0]) * (pts[c][1] - pts[a][1]) - (pts[b][1] - pts[a][1]) * (pts[c][0] - pts[a][0]);
    };
    if (e.u == f.u || e.u == f.v || e.v == f.u || e.v == f.v) return false;
    return orient(e.u, e.v, f.u) * orient(e.u, e.v, f.v) < 0 && orient(f.u, f.v, e.u) * orient(f.u, f.v, e.v) < 0;
  };
  for (size_t a = 0; a < g.edges.size(); ++a)
    for (size_t b = a + 1; b < g.edges.size(); ++b)
      if (cross(g.edges[a], g.edges[b])) g.conflicts.push_back({int(a), int(b)});
  return g;
}

/// Harder for the integer program: 8 nearest neighbours (weights rounded lengths x 100 plus a random
/// height), and half of the edge pairs whose midpoints are closer than 0.04 conflict: CBC branches.
MatchingGraph nearbyConflictGraph(unsigned seed, int n) {
  std::uniform_real_distribution<double> u01(0, 1);
  PlanarGraph planar = nearestNeighbourGraph(seed, n, 8, [&u01](int a, int b, double d, std::mt19937& rng) {
    return edge(a, b, std::round(d * 100), std::floor(4 * u01(rng)));
  });
  const auto& pts = planar.pts;
  MatchingGraph& g = planar.graph;
  for (size_t a = 0; a < g.edges.size(); ++a)
    for (size_t b = a + 1; b < g.edges.size(); ++b) {
      const auto &e = g.edges[a], &f = g.edges[b];
      if (e.u == f.u || e.u == f.v || e.v == f.u || e.v == f.v) continue;
      const double dx = pts[e.u][0] + pts[e.v][0] - pts[f.u][0] - pts[f.v][0];
      const double dy = pts[e.u][1] + pts[e.v][1] - pts[f.u][1] - pts[f.v][1];
      if (std::hypot(dx, dy) < 0.08 && u01(planar.rng) < 0.5) g.conflicts.push_back({int(a), int(b)});
    }
  return g;
}

}  // namespace

TEST(MatchingSuite, PaperToySquare) {
  // Four singularities at the corners of a unit square, two ports each pointing along the sides;
  // every pair of ports of different corners is a candidate (6 corner pairs x 4 = 24 edges).
  MatchingGraph g;
  g.ports.resize(8);  // corner c has ports 2c (along +side) and 2c+1 (along the previous side)
  auto sideEdge = [](int a, int b) { return (b == (a + 1) % 4); };
  std::vector<int> squareEdges;
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b)
      for (int pa = 0; pa < 2; ++pa)
        for (int pb = 0; pb < 2; ++pb) {
          // Side a->a+1 uses a's "next" port (0) and b's "previous" port (1), and the closing side 3->0 likewise.
          bool aligned = (sideEdge(a, b) && pa == 0 && pb == 1) || (a == 0 && b == 3 && pa == 1 && pb == 0);
          if (aligned) squareEdges.push_back(int(g.edges.size()));
          const bool diagonal = (b - a) == 2;
          g.edges.push_back(edge(2 * a + pa, 2 * b + pb, aligned ? 0.0 : (diagonal ? 1.0 : 1.0),
                                 aligned ? 0.0 : (diagonal ? 1.0 : 0.5)));
        }
  ASSERT_EQ(g.edges.size(), 24u);
  ASSERT_EQ(squareEdges.size(), 4u);
  // The two diagonals cross: conflict.
  for (size_t a = 0; a < g.edges.size(); ++a)
    for (size_t b = a + 1; b < g.edges.size(); ++b) {
      // (A pair of values: std::minmax of temporaries returns references to them.)
      auto cornerPair = [&](size_t e) -> std::pair<int, int> { return std::minmax(g.edges[e].u / 2, g.edges[e].v / 2); };
      if (cornerPair(a) == std::pair(0, 2) && cornerPair(b) == std::pair(1, 3)) g.conflicts.push_back({int(a), int(b)});
    }
  MatchingResult r = solveMatching(g, {}, Context{});
  EXPECT_EQ(r.status, MatchingStatus::Optimal);
  EXPECT_EQ(r.objective, 0.0);
  EXPECT_EQ(r.chosen, squareEdges);
  EXPECT_EQ(checkMatching(g, r.chosen), "");
  EXPECT_EQ(r.rounds, 0);
}

// Ports A, B, C, D (0-3) and all six edges; the cheap pair AB, CD conflicts. The row of that conflict
// alone, x_AB + x_CD <= 1, leaves the relaxation at x_AB = x_CD = 1/2 (objective 11.5 instead of 20),
// so CBC had to branch. AC and BC share a port with each of AB and CD: the clique grown with the
// ports, x_AB + x_CD + x_AC + x_BC <= 1, makes the relaxation integral, and no CBC round is needed.
TEST(MatchingSuite, PortCliquesCloseTheRelaxation) {
  MatchingGraph g;
  g.ports.resize(4);
  g.edges = {edge(0, 1, 1), edge(2, 3, 1), edge(0, 2, 10), edge(1, 3, 10), edge(0, 3, 11), edge(1, 2, 11)};
  g.conflicts = {{0, 1}};
  const MatchingResult r = solveMatching(g, {}, Context{});
  EXPECT_EQ(r.status, MatchingStatus::Optimal);
  EXPECT_EQ(r.chosen, (std::vector<int>{2, 3}));
  EXPECT_DOUBLE_EQ(r.objective, 20.0);
  EXPECT_EQ(r.rounds, 0) << r.message;
  EXPECT_NE(r.message.find("linear relaxation"), std::string::npos) << r.message;
}

// A random graph of 60 real ports without fixed edges, and its weights at alpha 5.
std::pair<MatchingGraph, std::vector<double>> freeRandomGraph() {
  std::mt19937 rng(7);
  MatchingGraph g = randomGraph(rng, 60);
  for (auto& port : g.ports) port.isVirtual = false;
  for (auto& e : g.edges) e.fixed = false;
  std::vector<double> weights(g.edges.size());
  for (size_t e = 0; e < g.edges.size(); ++e) weights[e] = g.edgeWeight(e, 5.0);
  return {g, weights};
}

// The relaxation's simplex stops at a cancel (Cheese's first solve took seconds, and a cancel had
// to wait for it) and then reports Failed instead of a point; without one it solves.
TEST(MatchingSuite, RelaxationStopsAtCancel) {
  const auto [g, weights] = freeRandomGraph();
  std::vector<double> x;
  double objective = 0.0;
  detail::MatchingRelaxation relaxation(g, weights);
  const std::atomic<bool> cancel{true};
  EXPECT_EQ(relaxation.solve(x, objective, &cancel), detail::MatchingRelaxation::Status::Failed);
  EXPECT_TRUE(x.empty());
  EXPECT_EQ(relaxation.solve(x, objective), detail::MatchingRelaxation::Status::Optimal);  // goes on from there
  EXPECT_EQ(x.size(), g.edges.size());
}

// ... and at its deadline, the matching's time limit: on a flattened cup's dense graph one simplex
// of the relaxation had run for minutes past a 10 s limit.
TEST(MatchingSuite, RelaxationStopsAtItsDeadline) {
  const auto [g, weights] = freeRandomGraph();
  std::vector<double> x;
  double objective = 0.0;
  detail::MatchingRelaxation relaxation(g, weights);
  const auto past = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  EXPECT_EQ(relaxation.solve(x, objective, nullptr, past), detail::MatchingRelaxation::Status::Failed);
  EXPECT_TRUE(x.empty());
  const auto later = std::chrono::steady_clock::now() + std::chrono::hours(1);
  EXPECT_EQ(relaxation.solve(x, objective, nullptr, later), detail::MatchingRelaxation::Status::Optimal);
  EXPECT_EQ(x.size(), g.edges.size());
}

// Inside CBC's search too a simplex stops at a cancel, not only between nodes (on Wheel at 60 degrees
// one re-solve inside the search ran over 20 minutes of a 60 s limit, and a cancel waited as long).
// A search stopped so has pruned nodes it never solved: it must not claim optimality, infeasibility
// or a bound. Without the cancel the same program is solved to its optimum.
TEST(MatchingSuite, IntegerSearchStopsItsSimplexAtCancel) {
  std::mt19937 rng(7);
  MatchingGraph g = randomGraph(rng, 60);
  for (auto& port : g.ports) port.isVirtual = false;
  for (auto& e : g.edges) e.fixed = false;
  g.conflicts.clear();  // the search gets no conflict rows here (noRows)
  std::vector<double> weights(g.edges.size());
  for (size_t e = 0; e < g.edges.size(); ++e) weights[e] = g.edgeWeight(e, 5.0);
  const detail::MatchingRelaxation relaxation(g, weights);  // not solved: CBC's first simplex starts from scratch
  const detail::MatchingRelaxation::RowSeparator noRows = [](const double*) {
    return std::vector<detail::MatchingRelaxation::Row>{};
  };
  const std::atomic<bool> cancel{true};
  const auto stopped = relaxation.solveInteger(nullptr, 30.0, noRows, false, &cancel, nullptr, nullptr);
  EXPECT_TRUE(stopped.lpStopped);
  EXPECT_FALSE(stopped.provenOptimal);
  EXPECT_FALSE(stopped.provenInfeasible);
  EXPECT_TRUE(std::isinf(stopped.bound) || stopped.bound < -1e300) << stopped.bound;
  const auto solved = relaxation.solveInteger(nullptr, 30.0, noRows, false, nullptr, nullptr, nullptr);
  EXPECT_FALSE(solved.lpStopped);
  EXPECT_TRUE(solved.provenOptimal);
  ASSERT_TRUE(solved.solved);
  std::vector<int> chosen;
  for (size_t e = 0; e < solved.x.size(); ++e)
    if (solved.x[e]) chosen.push_back(int(e));
  EXPECT_EQ(checkMatching(g, chosen), "");
}

TEST(MatchingSuite, RandomInstancesMatchExhaustiveSearch) {
  std::mt19937 rng(12345);
  int withConflictRounds = 0, byRelaxation = 0, infeasible = 0;
  for (int instance = 0; instance < 150; ++instance) {
    MatchingGraph g = randomGraph(rng, 4 + 2 * (instance % 4));
    const double alpha = (instance % 3) * 2.5;
    MatchingOptions options;
    options.alpha = alpha;
    MatchingResult r = solveMatching(g, options, Context{});
    const double expected = bruteForce(g, alpha);
    if (std::isinf(expected)) {
      EXPECT_EQ(r.status, MatchingStatus::Infeasible) << "instance " << instance;
      ++infeasible;
      continue;
    }
    ASSERT_EQ(r.status, MatchingStatus::Optimal) << "instance " << instance << ": " << r.message;
    EXPECT_NEAR(r.objective, expected, 1e-9) << "instance " << instance;
    EXPECT_EQ(checkMatching(g, r.chosen), "") << "instance " << instance;
    EXPECT_LE(r.lowerBound, r.objective + 1e-9);
    withConflictRounds += r.rounds > 0;
    byRelaxation += r.rounds == 0 && r.linearRounds > 0;
    // A re-solve seeded with the rows the first solve needed finds the same optimum in at most as
    // many rounds; seeded pairs that are not conflicts (here: every edge pair) must not constrain it.
    MatchingOptions seeded = options;
    seeded.initialConflictRows = r.conflictRowPairs;
    for (int a = 0; a < int(g.edges.size()); ++a)
      for (int b = a + 1; b < int(g.edges.size()); ++b) seeded.initialConflictRows.push_back({a, b});
    const MatchingResult again = solveMatching(g, seeded, Context{});
    ASSERT_EQ(again.status, MatchingStatus::Optimal) << "instance " << instance << ": " << again.message;
    EXPECT_NEAR(again.objective, expected, 1e-9) << "instance " << instance;
    EXPECT_LE(again.rounds, std::max(r.rounds, 1)) << "instance " << instance;
    // Re-solves from a hint (the previous solution): another alpha, and one chosen edge forbidden,
    // give the exhaustive optimum of the changed program.
    MatchingOptions other = options;
    other.alpha = alpha + 1.5;
    other.hint = r.chosen;
    const MatchingResult reweighted = solveMatching(g, other, Context{});
    const double expectedOther = bruteForce(g, other.alpha);
    ASSERT_EQ(reweighted.status, MatchingStatus::Optimal) << "instance " << instance << ": " << reweighted.message;
    EXPECT_NEAR(reweighted.objective, expectedOther, 1e-9) << "instance " << instance;
    MatchingGraph without = g;
    int dropped = -1;
    for (int e : r.chosen)
      if (!without.edges[e].fixed) {
        dropped = e;
        break;
      }
    if (dropped < 0) continue;
    without.edges[dropped].forbidden = true;
    MatchingOptions hinted = options;
    hinted.hint = r.chosen;
    const MatchingResult repaired = solveMatching(without, hinted, Context{});
    const double expectedWithout = bruteForce(without, alpha);
    if (std::isinf(expectedWithout)) {
      EXPECT_TRUE(repaired.chosen.empty()) << "instance " << instance;
    } else {
      ASSERT_EQ(repaired.status, MatchingStatus::Optimal) << "instance " << instance << ": " << repaired.message;
      EXPECT_NEAR(repaired.objective, expectedWithout, 1e-9) << "instance " << instance;
      EXPECT_EQ(checkMatching(without, repaired.chosen), "") << "instance " << instance;
    }
  }
  // The sample must exercise every path: CBC rounds, the linear relaxation alone, infeasibility.
  EXPECT_GT(withConflictRounds, 10);
  EXPECT_GT(byRelaxation, 5);
  EXPECT_GT(infeasible, 3);
}

TEST(MatchingSuite, InfeasibleNamesThePorts) {
  MatchingGraph g;
  g.ports.resize(5);
  g.edges = {edge(0, 1, 1), edge(1, 2, 1), edge(0, 2, 1), edge(3, 4, 1)};
  MatchingResult r = solveMatching(g, {}, Context{});
  EXPECT_EQ(r.status, MatchingStatus::Infeasible);
  EXPECT_FALSE(r.unmatchablePorts.empty());
  for (int p : r.unmatchablePorts) EXPECT_LT(p, 3);
  EXPECT_NE(r.message.find("port"), std::string::npos);

  // An isolated port is named.
  MatchingGraph lonely;
  lonely.ports.resize(3);
  lonely.edges = {edge(0, 1, 1)};
  lonely.ports[2].vertex = 17;
  lonely.ports[2].index = 2;
  r = solveMatching(lonely, {}, Context{});
  EXPECT_EQ(r.status, MatchingStatus::Infeasible);
  EXPECT_EQ(r.unmatchablePorts, std::vector<int>{2});
  EXPECT_NE(r.message.find("vertex 17"), std::string::npos) << r.message;

  // Perfect matchings exist, but every one has a conflict.
  MatchingGraph square;
  square.ports.resize(4);
  square.edges = {edge(0, 1, 1), edge(2, 3, 1), edge(1, 2, 1), edge(3, 0, 1)};
  square.conflicts = {{0, 1}, {2, 3}};
  r = solveMatching(square, {}, Context{});
  EXPECT_EQ(r.status, MatchingStatus::Infeasible);
  EXPECT_NE(r.message.find("conflict-free"), std::string::npos);
}

TEST(MatchingSuite, PortsToLeaveOpenAreTheFewestAndTheCheapest) {
  // An odd triangle beside a matched pair: one port open, the one whose omission leaves the
  // cheapest edge (0-1, weight 1: port 2 open).
  MatchingGraph g;
  g.ports.resize(5);
  g.edges = {edge(0, 1, 1), edge(1, 2, 5), edge(0, 2, 3), edge(3, 4, 1)};
  EXPECT_EQ(portsToLeaveOpen(g, 5.0), std::vector<int>{2});
  // A star: only one of its leaves can be matched, the cheapest one (3).
  MatchingGraph star;
  star.ports.resize(4);
  star.edges = {edge(0, 1, 4), edge(0, 2, 6), edge(0, 3, 2)};
  EXPECT_EQ(portsToLeaveOpen(star, 5.0), (std::vector<int>{1, 2}));
  // Virtual ports may stay unmatched anyway; a graph with a perfect matching leaves none open.
  star.ports[1].isVirtual = star.ports[2].isVirtual = true;
  EXPECT_TRUE(portsToLeaveOpen(star, 5.0).empty());
  MatchingGraph square;
  square.ports.resize(4);
  square.edges = {edge(0, 1, 1), edge(2, 3, 1)};
  EXPECT_TRUE(portsToLeaveOpen(square, 5.0).empty());
  // Fixed edges that share a port: no open port mends that.
  MatchingGraph clash;
  clash.ports.resize(3);
  clash.edges = {edge(0, 1, 1, 0, true), edge(1, 2, 1, 0, true)};
  EXPECT_TRUE(portsToLeaveOpen(clash, 5.0).empty());

  // Random graphs without conflicts: with the ports left open made virtual, a perfect matching
  // exists, and no set with fewer open ports lets one exist (brute force over the subsets).
  std::mt19937 rng(7);
  int infeasible = 0;
  for (int trial = 0; trial < 200; ++trial) {
    MatchingGraph r = randomGraph(rng, 3 + trial % 8);
    r.conflicts.clear();
    for (auto& e : r.edges) e.fixed = false;
    for (auto& port : r.ports) port.isVirtual = false;
    for (auto& e : r.edges)
      if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.5) e.forbidden = true;  // sparser
    const std::vector<int> open = portsToLeaveOpen(r, 5.0);
    const bool perfect = std::isfinite(bruteForce(r, 5.0));
    EXPECT_EQ(open.empty(), perfect) << "trial " << trial;
    if (perfect) continue;
    ++infeasible;
    MatchingGraph relaxed = r;
    for (int p : open) relaxed.ports[size_t(p)].isVirtual = true;
    EXPECT_TRUE(std::isfinite(bruteForce(relaxed, 5.0))) << "trial " << trial;
    const int n = int(r.ports.size());
    for (unsigned mask = 0; mask < (1u << n); ++mask) {
      if (__builtin_popcount(mask) >= int(open.size())) continue;
      MatchingGraph fewer = r;
      for (int p = 0; p < n; ++p) fewer.ports[size_t(p)].isVirtual = (mask >> p) & 1u;
      EXPECT_FALSE(std::isfinite(bruteForce(fewer, 5.0))) << "trial " << trial << ": fewer open ports suffice";
    }
  }
  EXPECT_GT(infeasible, 30);  // the check above ran on enough graphs without a perfect matching
}

TEST(MatchingSuite, PortsSharedByFixedEdgesAreSplit) {
  // Two creases from port 1 (0-1 and 1-2, fixed) and a free pair 3-4: no matching holds both
  // creases; after the split, port 1's copy (port 5) takes the second, and the matching is perfect.
  MatchingGraph g;
  g.ports.resize(5);
  g.ports[1].vertex = 42;
  g.ports[1].index = 3;
  g.edges = {edge(0, 1, 1, 0, true), edge(1, 2, 1, 0, true), edge(3, 4, 2), edge(2, 3, 1)};
  EXPECT_EQ(solveMatching(g, {}, Context{}).status, MatchingStatus::Infeasible);
  MatchingGraph split = g;
  EXPECT_EQ(splitPortsSharedByFixedEdges(split), std::vector<int>{1});
  ASSERT_EQ(split.ports.size(), 6u);
  EXPECT_EQ(split.ports[5].vertex, 42);
  EXPECT_EQ(split.ports[5].index, 3);
  EXPECT_EQ(split.edges[0].v, 1);
  EXPECT_EQ(split.edges[1].u, 5);
  const MatchingResult r = solveMatching(split, {}, Context{});
  ASSERT_EQ(r.status, MatchingStatus::Optimal);
  EXPECT_EQ(r.chosen, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(checkMatching(split, r.chosen), "");
  // Nothing shared: nothing changes.
  MatchingGraph plain = split;
  EXPECT_TRUE(splitPortsSharedByFixedEdges(plain).empty());
  EXPECT_EQ(plain.ports.size(), split.ports.size());
}

TEST(MatchingSuite, FixedAndVirtualPorts) {
  MatchingGraph g;
  g.ports.resize(6);
  g.ports[4].isVirtual = g.ports[5].isVirtual = true;
  g.edges = {edge(0, 1, 1), edge(2, 3, 1), edge(0, 2, 10, 0, true), edge(1, 4, 1), edge(3, 5, 1), edge(1, 3, 50),
             edge(4, 5, 0)};
  MatchingResult r = solveMatching(g, {}, Context{});
  ASSERT_EQ(r.status, MatchingStatus::Optimal);
  EXPECT_EQ(checkMatching(g, r.chosen), "");
  EXPECT_TRUE(std::count(r.chosen.begin(), r.chosen.end(), 2));  // the fixed edge
  EXPECT_EQ(r.objective, 12.0);                                   // 0-2 fixed, 1-4, 3-5
  EXPECT_NE(checkMatching(g, {3, 4}), "");                        // fixed edge missing
  EXPECT_NE(checkMatching(g, {2, 3, 4, 6}), "");                  // virtual port used twice

  MatchingGraph clash = g;
  clash.edges[0].fixed = true;  // shares port 0 with the other fixed edge
  EXPECT_EQ(solveMatching(clash, {}, Context{}).status, MatchingStatus::Infeasible);
}

TEST(MatchingSuite, TimeLimitReturnsAFeasibleSolutionWhenKnown) {
  const MatchingGraph g = geometricGraph(7, 160);
  MatchingOptions quick;
  quick.timeLimit = 0.2;
  MatchingResult r = solveMatching(g, quick, Context{});
  EXPECT_LT(r.timeS, 5.0);
  if (!r.chosen.empty()) {
    EXPECT_EQ(checkMatching(g, r.chosen), "");
    EXPECT_TRUE(r.status == MatchingStatus::Optimal || r.status == MatchingStatus::TimeLimit);
  } else {
    EXPECT_NE(r.status, MatchingStatus::Optimal);
  }
  // Deterministic: the same input gives the same answer.
  MatchingOptions generous;
  generous.timeLimit = 30;
  MatchingResult a = solveMatching(g, generous, Context{}), b = solveMatching(g, generous, Context{});
  EXPECT_EQ(a.chosen, b.chosen);
  EXPECT_EQ(a.status, b.status);
}

// A dense graph (as a folded parameterization gives: a flattened cup had 10,760 edges and 7 million
// conflicts, 1,300 per edge) within its time limit: the cliques grown round every violated pair's
// conflict neighbourhood, and those of CBC's separation, stop at the limit; before, their cliques
// alone took minutes.
TEST(MatchingSuite, DenseConflictsStayWithinTheTimeLimit) {
  MatchingGraph g;
  const int ports = 400;
  g.ports.resize(ports);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> length(1.0, 10.0);
  for (int p = 0; p < ports; ++p)
    for (int k = 1; k <= 12; ++k) g.edges.push_back(edge(p, (p + k * 7 + 1) % ports, length(rng), length(rng)));
  std::uniform_int_distribution<int> pick(0, int(g.edges.size()) - 1);
  for (int k = 0; k < 1500000; ++k) {
    const int a = pick(rng), b = pick(rng);
    if (a != b) g.conflicts.push_back({std::min(a, b), std::max(a, b)});
  }
  std::sort(g.conflicts.begin(), g.conflicts.end());
  g.conflicts.erase(std::unique(g.conflicts.begin(), g.conflicts.end()), g.conflicts.end());
  MatchingOptions options;
  options.timeLimit = 2.0;
  const auto start = std::chrono::steady_clock::now();
  const MatchingResult r = solveMatching(g, options, Context{});
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 8.0) << matchingStatusName(r.status) << ": " << r.message;
  if (!r.chosen.empty()) EXPECT_EQ(checkMatching(g, r.chosen), "");
}

TEST(MatchingSuite, NearOptimalStopKeepsItsGapToTheProvenBound) {
  // From the start (after 0 s) and with a gap of 100 %, the search stops at its first node with a
  // conflict-free incumbent: the result is a valid matching whose objective is within the gap of
  // the lower bound, and that bound is below the proven optimum of the full search.
  int stoppedEarly = 0;
  for (unsigned seed : {1u, 2u, 3u}) {
    const MatchingGraph g = nearbyConflictGraph(seed, 280);
    MatchingOptions full;
    full.timeLimit = 60;
    full.nearOptimalGap = 0;
    const MatchingResult optimum = solveMatching(g, full, Context{});
    ASSERT_EQ(optimum.status, MatchingStatus::Optimal) << seed;
    MatchingOptions hasty = full;
    hasty.nearOptimalGap = 1.0;
    hasty.nearOptimalAfterSeconds = 0;
    const MatchingResult near = solveMatching(g, hasty, Context{});
    ASSERT_TRUE(near.status == MatchingStatus::NearOptimal || near.status == MatchingStatus::Optimal) << seed;
    EXPECT_EQ(checkMatching(g, near.chosen), "") << seed;
    EXPECT_LE(near.lowerBound, optimum.objective + 1e-6) << seed;
    EXPECT_GE(near.objective, optimum.objective - 1e-6) << seed;
    EXPECT_LE(near.objective, 2.0 * near.lowerBound + 1e-6) << seed;
    if (near.status == MatchingStatus::NearOptimal) {
      ++stoppedEarly;
      EXPECT_LT(near.lowerBound, near.objective) << seed;
      EXPECT_NE(near.message.find("% of the optimum"), std::string::npos) << near.message;
    } else {
      EXPECT_NEAR(near.objective, optimum.objective, 1e-6) << seed;
    }
  }
  EXPECT_GT(stoppedEarly, 0);  // the stop itself was exercised
}

TEST(MatchingSuite, JsonRoundTripAndValidation) {
  MatchingGraph g;
  g.ports.resize(4);
  g.ports[3].isVirtual = true;
  g.edges = {edge(0, 1, 2, 1), edge(2, 3, 1, 0, true), edge(0, 2, 5)};
  g.edges[2].weight = 7;
  g.conflicts = {{0, 2}};
  MatchingGraph back = graphFromJson(graphToJson(g));
  EXPECT_EQ(graphToJson(back), graphToJson(g));
  EXPECT_EQ(back.edgeWeight(2, 5.0), 7.0);
  EXPECT_EQ(back.edgeWeight(0, 5.0), 7.0);
  auto bad = graphToJson(g);
  bad["edges"][0]["ports"] = {0, 9};
  EXPECT_INPUT_ERROR(graphFromJson(bad), "graph edge 0");
  bad = graphToJson(g);
  bad["conflicts"] = {{0, 0}};
  EXPECT_INPUT_ERROR(graphFromJson(bad), "conflict 0");
  EXPECT_INPUT_ERROR(graphFromJson(nlohmann::json::object()), "format");
}

TEST(MatchingSuite, NoGoodSetsAreAvoided) {
  // Two perfect matchings of a 4-cycle; forbidding the cheaper combination yields the other one.
  MatchingGraph g;
  g.ports.resize(4);
  g.edges = {edge(0, 1, 1), edge(2, 3, 1), edge(1, 2, 5), edge(3, 0, 5)};
  MatchingResult plain = solveMatching(g, {}, Context{});
  EXPECT_EQ(plain.chosen, (std::vector<int>{0, 1}));
  g.noGoods = {{0, 1}};
  MatchingResult r = solveMatching(g, {}, Context{});
  EXPECT_EQ(r.status, MatchingStatus::Optimal);
  EXPECT_EQ(r.chosen, (std::vector<int>{2, 3}));
  EXPECT_EQ(checkMatching(g, r.chosen), "");
  EXPECT_NE(checkMatching(g, {0, 1}), "");
}

// The local search behind solveMatching's conflict-free start, on its own: four ports with three
// perfect matchings, two of which violate a conflict; from the cheapest (conflicting) one it must
// reach the only conflict-free one, and with all three conflicting it must give up.
TEST(MatchingSuite, ConflictRepairReachesTheConflictFreeMatching) {
  MatchingGraph g;
  g.ports.resize(4);
  g.edges = {edge(0, 1, 1), edge(2, 3, 1), edge(0, 2, 5), edge(1, 3, 5), edge(0, 3, 9), edge(1, 2, 9)};
  g.conflicts = {{0, 1}, {2, 3}};
  const std::vector<int> repaired = detail::repairConflicts(g, {0, 1}, 5.0, 1.0, Context{});
  EXPECT_EQ(repaired, (std::vector<int>{4, 5}));
  EXPECT_EQ(checkMatching(g, repaired), "");
  g.conflicts.push_back({4, 5});
  EXPECT_TRUE(detail::repairConflicts(g, {0, 1}, 5.0, 0.2, Context{}).empty());
  // A start that is not a perfect matching is an input error, not a silent result.
  EXPECT_THROW(detail::repairConflicts(g, {0}, 5.0, 0.2, Context{}), InputError);
  // A conflict-free start that completes a no-good (a re-solve after a non-quad patch) is moved off
  // it, to the lighter of the two other matchings.
  g.conflicts.clear();
  g.noGoods = {{0, 1}};
  const std::vector<int> offNoGood = detail::repairConflicts(g, {0, 1}, 5.0, 1.0, Context{});
  EXPECT_EQ(offNoGood, (std::vector<int>{2, 3}));
  EXPECT_EQ(checkMatching(g, offNoGood), "");
}

// Two squares of ports, each of whose two perfect matchings violates a conflict pair: the heuristic
// has its fewest (2 pairs) at once and stops 100 steps later instead of running all 400 (Elk's first
// graph: 2.2 s spent after its fewest). Where a conflict-free matching exists it stops there.
TEST(MatchingSuite, FewestConflictsStopsWhenItNoLongerGains) {
  MatchingGraph g;
  g.ports.resize(8);
  for (int s = 0; s < 2; ++s) {
    const int p = 4 * s, e = 4 * s;
    g.edges.push_back(edge(p, p + 1, 1.0));
    g.edges.push_back(edge(p + 2, p + 3, 1.0));
    g.edges.push_back(edge(p, p + 2, 2.0));
    g.edges.push_back(edge(p + 1, p + 3, 2.0));
    g.conflicts.push_back({e, e + 1});
    g.conflicts.push_back({e + 2, e + 3});
  }
  MatchingOptions options;
  options.timeLimit = 60;
  size_t violated = 0;
  const MatchingResult relaxed = solveMatchingFewestConflicts(g, options, Context{}, &violated);
  EXPECT_EQ(violated, 2u);
  EXPECT_EQ(relaxed.status, MatchingStatus::Feasible);
  EXPECT_EQ(relaxed.chosen.size(), 4u);
  EXPECT_EQ(checkMatching(g, relaxed.chosen).rfind("conflicting", 0), 0u);  // perfect, two pairs violated
  EXPECT_EQ(relaxed.heuristicSteps, 101);  // step 0 had the fewest; steps 1-100 brought none fewer
  EXPECT_EQ(matchingStats(relaxed)["heuristic_steps"], 101);

  g.conflicts.pop_back();  // the second square's crossing matching is free now
  const MatchingResult free = solveMatchingFewestConflicts(g, options, Context{}, &violated);
  EXPECT_EQ(violated, 1u);  // the first square still violates one
  EXPECT_LT(free.heuristicSteps, 101 + 50);
  g.conflicts.erase(g.conflicts.begin() + 1);  // and the first's too
  const MatchingResult none = solveMatchingFewestConflicts(g, options, Context{}, &violated);
  EXPECT_EQ(violated, 0u);
  EXPECT_EQ(checkMatching(g, none.chosen), "");
  EXPECT_LT(none.heuristicSteps, 101);
}

// On random graphs with virtual ports, fixed edges and conflicts, from the fewest-conflicts
// matching: whatever the repair returns is a valid conflict-free matching, it gives up exactly
// when exhaustive search finds no conflict-free perfect matching, and it finds one on most of the
// others.
TEST(MatchingSuite, ConflictRepairIsValidOnRandomGraphs) {
  std::mt19937 rng(11);
  int feasible = 0, repairedCount = 0, started = 0;
  for (int trial = 0; trial < 150; ++trial) {
    const MatchingGraph g = randomGraph(rng, 6 + trial % 7);
    if (g.edges.empty()) continue;
    MatchingOptions options;
    options.timeLimit = 0.2;
    const MatchingResult start = solveMatchingFewestConflicts(g, options, Context{});
    if (start.chosen.empty()) continue;
    ++started;
    const bool exists = std::isfinite(bruteForce(g, options.alpha));
    const std::vector<int> repaired = detail::repairConflicts(g, start.chosen, options.alpha, 0.05, Context{});
    if (!repaired.empty()) {
      EXPECT_TRUE(exists) << "trial " << trial;
      EXPECT_EQ(checkMatching(g, repaired), "") << "trial " << trial;
      ++repairedCount;
    }
    feasible += exists;
  }
  EXPECT_GT(started, 60);
  EXPECT_GT(feasible, 20);
  EXPECT_GE(repairedCount, feasible * 8 / 10) << repairedCount << " of " << feasible;
}
