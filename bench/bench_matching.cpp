// Matching benchmark on random geometric instances (points in the unit square, k nearest
// neighbours as candidate edges, crossing edges as conflicts), the kind of instance toolchain.md
// times (400 ports / ~3.2k edges / ~18k conflicts), with noisy weights so that conflicts bind. Usage: bench_matching [ports] [k] [seed] [out.json]
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "quadmatch/matching.h"

using namespace quadmatch;

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 400;
  const int k = argc > 2 ? std::atoi(argv[2]) : 12;
  const unsigned seed = argc > 3 ? unsigned(std::atoi(argv[3])) : 1;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<std::array<double, 2>> pts(static_cast<size_t>(n));
  for (auto& p : pts) p = {u01(rng), u01(rng)};
  MatchingGraph g;
  g.ports.resize(size_t(n));
  std::vector<std::pair<int, int>> seen;
  for (int a = 0; a < n; ++a) {
    std::vector<std::pair<double, int>> near;
    for (int b = 0; b < n; ++b)
      if (b != a) near.push_back({std::hypot(pts[a][0] - pts[b][0], pts[a][1] - pts[b][1]), b});
    std::partial_sort(near.begin(), near.begin() + k, near.end());
    for (int j = 0; j < k; ++j) seen.push_back(std::minmax(a, near[j].second));
  }
  std::sort(seen.begin(), seen.end());
  seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
  for (auto [a, b] : seen) {
    MatchingGraph::Edge e;
    e.u = a;
    e.v = b;
    // Noisy weights: Euclidean weights alone make the optimum non-crossing, i.e. conflict-free.
    e.lBase = 100 * std::hypot(pts[a][0] - pts[b][0], pts[a][1] - pts[b][1]) * (0.3 + 1.4 * u01(rng));
    g.edges.push_back(e);
  }
  auto orient = [&](int a, int b, int c) {
    return (pts[b][0] - pts[a][0]) * (pts[c][1] - pts[a][1]) - (pts[b][1] - pts[a][1]) * (pts[c][0] - pts[a][0]);
  };
  for (size_t a = 0; a < g.edges.size(); ++a)
    for (size_t b = a + 1; b < g.edges.size(); ++b) {
      const auto &e = g.edges[a], &f = g.edges[b];
      if (e.u == f.u || e.u == f.v || e.v == f.u || e.v == f.v) continue;
      if (orient(e.u, e.v, f.u) * orient(e.u, e.v, f.v) < 0 && orient(f.u, f.v, e.u) * orient(f.u, f.v, e.v) < 0)
        g.conflicts.push_back({int(a), int(b)});
    }
  if (argc > 4) std::ofstream(argv[4]) << graphToJson(g).dump() << "\n";
  MatchingOptions options;
  options.timeLimit = 120;
  MatchingResult r = solveMatching(g, options, Context{});
  const std::string check = r.chosen.empty() ? "no solution" : checkMatching(g, r.chosen);
  std::printf("ports %d edges %zu conflicts %zu -> %s objective %.3f bound %.3f rounds %d rows %d time %.3f s check: %s\n",
              n, g.edges.size(), g.conflicts.size(), matchingStatusName(r.status), r.objective, r.lowerBound, r.rounds,
              r.conflictRows, r.timeS, check.empty() ? "valid" : check.c_str());
  return check.empty() ? 0 : 1;
}
