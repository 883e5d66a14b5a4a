#include "quadmatch/matching.h"

#include <lemon/list_graph.h>
#include <lemon/matching.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <limits>
#include <numeric>
#include <random>
#include <map>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>
#include <tuple>

#include "quadmatch/errors.h"

namespace quadmatch {

const char* matchingStatusName(MatchingStatus status) {
  switch (status) {
    case MatchingStatus::Optimal: return "optimal";
    case MatchingStatus::Feasible: return "feasible";
    case MatchingStatus::TimeLimit: return "time_limit";
    case MatchingStatus::NearOptimal: return "near_optimal";
    default: return "infeasible";
  }
}

void MatchingGraph::validate() const {
  const int nPorts = int(ports.size());
  for (size_t e = 0; e < edges.size(); ++e) {
    const Edge& edge = edges[e];
    if (edge.u < 0 || edge.v < 0 || edge.u >= nPorts || edge.v >= nPorts)
      throw InputError("graph edge " + std::to_string(e) + " joins ports " + std::to_string(edge.u) + " and " +
                       std::to_string(edge.v) + ", but there are " + std::to_string(nPorts) + " ports");
    if (edge.u == edge.v) throw InputError("graph edge " + std::to_string(e) + " is a loop at port " + std::to_string(edge.u));
    if (!std::isfinite(edge.lBase) || !std::isfinite(edge.lHeight) || !std::isfinite(edge.weight))
      throw InputError("graph edge " + std::to_string(e) + " has a non-finite length or weight");
    // (CBC's simplex asserts its costs are below 1e25; far below that, sums of weights lose all digits.)
    if (std::max({std::abs(edge.weight), std::abs(edge.lBase), std::abs(edge.lHeight)}) > 1e15)
      throw InputError("graph edge " + std::to_string(e) + " has a length or weight beyond 1e15");
  }
  for (size_t c = 0; c < conflicts.size(); ++c) {
    auto [a, b] = conflicts[c];
    if (a < 0 || b < 0 || size_t(a) >= edges.size() || size_t(b) >= edges.size() || a == b)
      throw InputError("conflict " + std::to_string(c) + " (" + std::to_string(a) + ", " + std::to_string(b) +
                       ") must name two different edges of " + std::to_string(edges.size()));
  }
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::string describePort(const MatchingGraph& graph, int p) {
  const auto& port = graph.ports[p];
  std::string s = "port " + std::to_string(p);
  if (port.vertex >= 0) s += " (vertex " + std::to_string(port.vertex) + ", port " + std::to_string(port.index) + ")";
  return s;
}

struct BlossomResult {
  bool perfect = false;
  std::vector<int> chosen;             ///< edge ids
  std::vector<int> unmatchablePorts;   ///< when not perfect
  std::vector<int> openPorts;          ///< with an open cost: the non-virtual ports left unmatched
};

/// Minimum-weight matching covering every non-virtual port, by LEMON's blossom algorithm on the
/// graph doubled with a mirror copy: each virtual port may pair with its own mirror (stay unmatched).
/// A perfect matching of the double is two matchings of the original; the cheaper one is optimal.
/// With `openCost`, every other port may pair with its mirror too, at that cost (then a perfect
/// matching of the double always exists; both halves leave the same ports open).
BlossomResult blossomMatching(const MatchingGraph& graph, const std::vector<long long>& intWeights,
                              const std::vector<char>& excluded, const long long* openCost = nullptr) {
  BlossomResult result;
  const size_t nPorts = graph.ports.size();
  std::vector<char> covered(nPorts, 0);
  for (size_t e = 0; e < graph.edges.size(); ++e)
    if (graph.edges[e].fixed) {
      covered[graph.edges[e].u] = covered[graph.edges[e].v] = 1;
      result.chosen.push_back(int(e));
    }
  lemon::ListGraph g;
  std::vector<lemon::ListGraph::Node> original(nPorts, lemon::INVALID), mirror(nPorts, lemon::INVALID);
  std::vector<int> nodePort;
  for (size_t p = 0; p < nPorts; ++p)
    if (!covered[p]) {
      original[p] = g.addNode();
      mirror[p] = g.addNode();
    }
  lemon::ListGraph::EdgeMap<long long> weight(g);
  std::vector<std::pair<lemon::ListGraph::Edge, int>> originalEdges, mirrorEdges;
  std::vector<int> degree(nPorts, 0);
  for (size_t e = 0; e < graph.edges.size(); ++e) {
    const auto& edge = graph.edges[e];
    if (edge.fixed || edge.forbidden || excluded[e] || covered[edge.u] || covered[edge.v]) continue;
    auto a = g.addEdge(original[edge.u], original[edge.v]);
    auto b = g.addEdge(mirror[edge.u], mirror[edge.v]);
    weight[a] = weight[b] = -intWeights[e];  // LEMON maximises
    originalEdges.emplace_back(a, int(e));
    mirrorEdges.emplace_back(b, int(e));
    ++degree[edge.u];
    ++degree[edge.v];
  }
  std::vector<std::pair<lemon::ListGraph::Edge, int>> openEdges;
  for (size_t p = 0; p < nPorts; ++p)
    if (!covered[p] && graph.ports[p].isVirtual) {
      weight[g.addEdge(original[p], mirror[p])] = 0;
    } else if (!covered[p] && openCost) {
      const auto edge = g.addEdge(original[p], mirror[p]);
      weight[edge] = -*openCost;
      openEdges.emplace_back(edge, int(p));
    }

  lemon::MaxWeightedPerfectMatching<lemon::ListGraph, lemon::ListGraph::EdgeMap<long long>> solver(g, weight);
  if (solver.run()) {
    for (auto [edge, p] : openEdges)
      if (solver.matching(edge)) result.openPorts.push_back(p);
    long long costA = 0, costB = 0;
    std::vector<int> a, b;
    for (auto [edge, id] : originalEdges)
      if (solver.matching(edge)) {
        a.push_back(id);
        costA += intWeights[id];
      }
    for (auto [edge, id] : mirrorEdges)
      if (solver.matching(edge)) {
        b.push_back(id);
        costB += intWeights[id];
      }
    const auto& best = costB < costA ? b : a;
    result.chosen.insert(result.chosen.end(), best.begin(), best.end());
    std::sort(result.chosen.begin(), result.chosen.end());
    result.perfect = true;
    return result;
  }
  // Diagnosis (Gallai-Edmonds): ports that some maximum matching leaves uncovered.
  lemon::MaxMatching<lemon::ListGraph> cardinality(g);
  cardinality.run();
  for (size_t p = 0; p < nPorts; ++p)
    if (!covered[p] && !graph.ports[p].isVirtual &&
        (degree[p] == 0 || cardinality.status(original[p]) == lemon::MaxMatching<lemon::ListGraph>::EVEN))
      result.unmatchablePorts.push_back(int(p));
  return result;
}

struct ConflictIndex {
  const MatchingGraph* graph;                ///< the graph indexed (it outlives the index)
  std::vector<std::vector<int>> neighbours;  ///< per edge: conflicting edges, sorted
  std::vector<std::vector<int>> portEdges;   ///< per port: its edges, in order (forbidden ones too)
  explicit ConflictIndex(const MatchingGraph& g)
      : graph(&g), neighbours(g.edges.size()), portEdges(g.ports.size()) {
    for (size_t e = 0; e < g.edges.size(); ++e) {
      portEdges[g.edges[e].u].push_back(int(e));
      portEdges[g.edges[e].v].push_back(int(e));
    }
    for (auto [a, b] : g.conflicts) {
      neighbours[a].push_back(b);
      neighbours[b].push_back(a);
    }
    for (auto& n : neighbours) {
      std::sort(n.begin(), n.end());
      n.erase(std::unique(n.begin(), n.end()), n.end());
    }
  }
  bool conflict(int a, int b) const { return std::binary_search(neighbours[a].begin(), neighbours[a].end(), b); }

  /// Violated pairs (a < b) among the chosen edges.
  std::vector<std::array<int, 2>> violated(const std::vector<int>& chosen) const {
    std::vector<std::array<int, 2>> out;
    std::vector<int> sorted = chosen;
    std::sort(sorted.begin(), sorted.end());
    for (int a : sorted)
      for (int b : neighbours[a])
        if (a < b && std::binary_search(sorted.begin(), sorted.end(), b)) out.push_back({a, b});
    return out;
  }

  /// Grows a violated pair (a, b) into a clique of pairwise incompatible edges, for one stronger row
  /// sum x <= 1: two edges are incompatible when they conflict or share a port (the degree rows
  /// allow one edge per port). The edges at the four ports of a and b are tried first: a conflict
  /// between two bundles of edges from the same ports then becomes one row instead of one per pair.
  /// Against cliques of conflicts alone (at most 16), same optima: Hand 34 -> 0.2 s, Armadillo quad
  /// 39 -> 0.5 s, Dragon 2.1 -> 1.2 s (the root bound is much closer).
  std::vector<int> clique(int a, int b) const {
    std::vector<int> members{a, b};
    auto sharePort = [&](int c, int m) {
      const MatchingGraph::Edge &ec = graph->edges[c], &em = graph->edges[m];
      return ec.u == em.u || ec.u == em.v || ec.v == em.u || ec.v == em.v;
    };
    auto tryAdd = [&](int c) {
      for (int m : members)
        if (m == c || !(sharePort(c, m) || conflict(c, m))) return;
      members.push_back(c);
    };
    for (int e : {b, a})
      for (int p : {graph->edges[e].u, graph->edges[e].v})
        for (int c : portEdges[p]) tryAdd(c);
    for (int c : neighbours[a]) tryAdd(c);
    std::sort(members.begin(), members.end());
    return members;
  }
};

std::vector<char> indicator(size_t n, const std::vector<int>& chosen) {
  std::vector<char> x(n, 0);
  for (int e : chosen) x[e] = 1;
  return x;
}

/// Whether the chosen edges contain every edge of some no-good set.
bool completesNoGood(const MatchingGraph& graph, const std::vector<int>& chosen) {
  const std::vector<char> x = indicator(graph.edges.size(), chosen);
  for (const auto& set : graph.noGoods)
    if (!set.empty() && std::all_of(set.begin(), set.end(), [&](int e) { return x[e] != 0; })) return true;
  return false;
}

std::vector<int> chosenFrom(const std::vector<char>& x) {
  std::vector<int> chosen;
  for (size_t e = 0; e < x.size(); ++e)
    if (x[e]) chosen.push_back(int(e));
  return chosen;
}

}  // namespace

double matchingObjective(const MatchingGraph& graph, const std::vector<int>& chosen, double alpha) {
  double sum = 0.0;
  for (int e : chosen) sum += graph.edgeWeight(size_t(e), alpha);
  return sum;
}

std::string checkMatching(const MatchingGraph& graph, const std::vector<int>& chosen) {
  std::vector<int> uses(graph.ports.size(), 0);
  std::vector<char> isChosen(graph.edges.size(), 0);
  for (int e : chosen) {
    if (e < 0 || size_t(e) >= graph.edges.size()) return "edge id " + std::to_string(e) + " out of range";
    if (isChosen[e]) return "edge " + std::to_string(e) + " chosen twice";
    isChosen[e] = 1;
    ++uses[graph.edges[e].u];
    ++uses[graph.edges[e].v];
  }
  for (size_t p = 0; p < graph.ports.size(); ++p) {
    if (uses[p] > 1) return describePort(graph, int(p)) + " is matched " + std::to_string(uses[p]) + " times";
    if (uses[p] == 0 && !graph.ports[p].isVirtual) return describePort(graph, int(p)) + " is not matched";
  }
  for (size_t e = 0; e < graph.edges.size(); ++e)
    if (graph.edges[e].fixed && !isChosen[e]) return "fixed edge " + std::to_string(e) + " is not chosen";
  for (size_t e = 0; e < graph.edges.size(); ++e)
    if (graph.edges[e].forbidden && isChosen[e]) return "forbidden edge " + std::to_string(e) + " is chosen";
  for (auto [a, b] : graph.conflicts)
    if (isChosen[a] && isChosen[b])
      return "conflicting edges " + std::to_string(a) + " and " + std::to_string(b) + " are both chosen";
  for (size_t k = 0; k < graph.noGoods.size(); ++k)
    if (!graph.noGoods[k].empty() &&
        std::all_of(graph.noGoods[k].begin(), graph.noGoods[k].end(), [&](int e) { return isChosen[e]; }))
      return "all edges of forbidden combination " + std::to_string(k) + " are chosen";
  return "";
}

namespace {
struct FewestConflicts {
  std::vector<int> chosen;  ///< empty when no perfect matching exists
  size_t violations = 0;
  int steps = 0;  ///< blossom solves
  std::vector<int> unmatchablePorts;
};

/// Lagrangian heuristic for the conflict pairs: blossom solves with the weights raised by the
/// multipliers of pairs found violated (subgradient steps), keeping the matching with the fewest
/// violated pairs (then the lowest objective). Stops at a conflict-free one, after `seconds`, or once
/// `stallIterations` have passed without fewer violated pairs.
FewestConflicts fewestConflicts(const MatchingGraph& graph, const ConflictIndex& conflicts,
                                const std::vector<double>& weights, double alpha, double seconds,
                                const Context& context,
                                const std::function<bool(const std::vector<int>&)>& improved = {},
                                int stallIterations = std::numeric_limits<int>::max()) {
  const auto start = Clock::now();
  const size_t nEdges = graph.edges.size();
  double meanWeight = 0.0;
  for (double w : weights) meanWeight += std::abs(w) / double(std::max<size_t>(1, nEdges));
  const std::vector<char> excluded(nEdges, 0);
  std::map<std::pair<int, int>, double> multiplier;  // lambda of each pair ever violated
  std::vector<double> penalty(nEdges, 0.0);
  FewestConflicts best;
  best.violations = std::numeric_limits<size_t>::max();
  double bestObjective = 0.0, step = meanWeight;
  int lastGain = 0;  // the iteration that found the fewest violated pairs so far
  for (int iteration = 0; iteration < 400 && since(start) < seconds && iteration - lastGain <= stallIterations;
       ++iteration) {
    double maxWeight = 0.0;
    for (size_t e = 0; e < nEdges; ++e) maxWeight = std::max(maxWeight, std::abs(weights[e] + penalty[e]));
    const double scale = maxWeight > 0 ? std::ldexp(1.0, 30) / maxWeight : 1.0;
    std::vector<long long> intWeights(nEdges);
    for (size_t e = 0; e < nEdges; ++e) intWeights[e] = std::llround((weights[e] + penalty[e]) * scale);
    BlossomResult solved = blossomMatching(graph, intWeights, excluded);
    ++best.steps;
    context.checkCancelled();
    if (!solved.perfect) {
      best.unmatchablePorts = solved.unmatchablePorts;
      break;
    }
    const auto violated = conflicts.violated(solved.chosen);
    const double objective = matchingObjective(graph, solved.chosen, alpha);
    if (violated.size() < best.violations || (violated.size() == best.violations && objective < bestObjective)) {
      const bool fewer = violated.size() < best.violations;
      if (fewer) lastGain = iteration;
      best.violations = violated.size();
      bestObjective = objective;
      best.chosen = solved.chosen;
      if (fewer && !violated.empty() && improved && improved(best.chosen)) break;
    }
    if (violated.empty()) break;
    // Subgradient step: raise the multipliers of violated pairs, let the satisfied ones decay.
    const std::vector<char> x = indicator(nEdges, solved.chosen);
    for (auto [a, b] : violated) multiplier[{a, b}] += step;
    for (auto& [pair, lambda] : multiplier)
      if (x[pair.first] + x[pair.second] < 1) lambda = std::max(0.0, lambda - 0.25 * step);
    std::fill(penalty.begin(), penalty.end(), 0.0);
    for (const auto& [pair, lambda] : multiplier) {
      penalty[pair.first] += lambda;
      penalty[pair.second] += lambda;
    }
    step *= 0.97;
  }
  if (best.chosen.empty()) best.violations = 0;
  std::sort(best.chosen.begin(), best.chosen.end());
  return best;
}
}  // namespace

namespace {
/// A perfect matching of the graph's ports (fixed edges in, forbidden ones out) that may still
/// violate conflict pairs or complete a no-good: what the local search can start from.
bool structurallyPerfect(const MatchingGraph& graph, const std::vector<int>& chosen) {
  const std::string problem = checkMatching(graph, chosen);
  return problem.empty() || problem.rfind("conflicting", 0) == 0 || problem.rfind("all edges of forbidden", 0) == 0;
}

/// Tabu search for a conflict-free perfect matching, from a perfect matching that violates conflict
/// pairs. A move takes out one edge of a violated pair and covers its two ports again along an
/// alternating path of at most `maxAdded` new edges (each new edge may take a port from its mate,
/// whose other port is then covered next); of all such paths the one leaving the fewest violated
/// pairs (then the least weight) is taken, even when it is worse, and the edges it took out stay
/// out for a while. This is the integer program's missing start on graphs where CBC finds no
/// conflict-free matching in time (Stanford Bunny, Armadillo): most violated pairs are undone by
/// swapping two to four separatrices. The conflict-free matching found is then made lighter by the
/// same paths. Returns it, or an empty vector: after `seconds`, or earlier once `stallSeconds` have
/// passed without fewer violated pairs (a search that still gains goes on: Cheese needs 2.5 s from
/// 72 violated pairs, gaining all the way, and failed in every 1 s search).
std::vector<int> repairConflictsWith(const MatchingGraph& graph, const ConflictIndex& conflicts,
                                     const std::vector<double>& weights, const std::vector<int>& start, double seconds,
                                     const Context& context, unsigned seed = 12345u,
                                     double stallSeconds = std::numeric_limits<double>::infinity()) {
  const auto begin = Clock::now();
  const size_t nEdges = graph.edges.size(), nPorts = graph.ports.size();
  // Paths of up to 4 new edges, from the 6 least conflicting (then lightest) candidates per port;
  // deeper ones when the search is stuck (below).
  constexpr int tenure = 5;
  int maxAdded = 4, branching = 6;
  const std::vector<std::vector<int>>& portEdges = conflicts.portEdges;
  std::vector<int> mateEdge(nPorts, -1), hits(nEdges, 0);  // hits: chosen edges conflicting with e
  std::vector<char> in(nEdges, 0);
  std::vector<int> chosenList, slot(nEdges, -1);  // the chosen edges, and where each is in that list
  long violations = 0;
  double weight = 0.0;
  auto add = [&](int e) {
    in[e] = 1;
    slot[e] = int(chosenList.size());
    chosenList.push_back(e);
    mateEdge[graph.edges[e].u] = mateEdge[graph.edges[e].v] = e;
    for (int n : conflicts.neighbours[e]) ++hits[n];
    violations += hits[e];
    weight += weights[e];
  };
  auto remove = [&](int e) {
    in[e] = 0;
    slot[chosenList.back()] = slot[e];
    chosenList[size_t(slot[e])] = chosenList.back();
    chosenList.pop_back();
    mateEdge[graph.edges[e].u] = mateEdge[graph.edges[e].v] = -1;
    for (int n : conflicts.neighbours[e]) --hits[n];
    violations -= hits[e];
    weight -= weights[e];
  };
  for (int e : start) add(e);

  // A move is a list of signed steps: +e added, ~e removed, applied in order.
  std::vector<int> steps, bestSteps;
  bool found = false;
  long bestViolations = 0;
  double bestWeight = 0.0;
  std::vector<long> tabuUntil(nEdges, -1);
  long iteration = 0;
  auto other = [&](int e, int p) { return graph.edges[e].u == p ? graph.edges[e].v : graph.edges[e].u; };
  auto consider = [&]() {
    if (!found || violations < bestViolations || (violations == bestViolations && weight < bestWeight)) {
      found = true;
      bestSteps = steps;
      bestViolations = violations;
      bestWeight = weight;
    }
  };
  // Covers the uncovered real ports in `open` (at most two), `added` new edges so far.
  std::function<void(std::array<int, 2>, int)> search = [&](std::array<int, 2> open, int added) {
    if (open[0] < 0) std::swap(open[0], open[1]);
    if (open[0] < 0) return consider();
    if (added == maxAdded) return;
    const int p = open[0];
    std::vector<std::tuple<int, double, int>> candidates;  // (hits after taking it, weight, edge)
    for (int x : portEdges[p]) {
      if (in[x] || tabuUntil[x] > iteration || graph.edges[x].forbidden) continue;
      const int q = other(x, p), m = mateEdge[q];
      if (m >= 0 && graph.edges[m].fixed) continue;
      candidates.emplace_back(hits[x] - (m >= 0 && conflicts.conflict(x, m) ? 1 : 0), weights[x], x);
    }
    const size_t keep = std::min<size_t>(candidates.size(), branching);
    std::partial_sort(candidates.begin(), candidates.begin() + long(keep), candidates.end());
    for (size_t k = 0; k < keep; ++k) {
      const int x = std::get<2>(candidates[k]), q = other(x, p), m = mateEdge[q];
      std::array<int, 2> next = {open[1] == q ? -1 : open[1], -1};
      if (m >= 0) {
        const int r = other(m, q);
        remove(m);
        steps.push_back(~m);
        if (!graph.ports[r].isVirtual) next[1] = r;
      }
      add(x);
      steps.push_back(x);
      search(next, added + 1);
      steps.pop_back();
      remove(x);
      if (m >= 0) {
        steps.pop_back();
        add(m);
      }
    }
  };

  // With e just taken out: the best way to cover its ports again (`found`, `bestSteps`, the first
  // of which is ~e).
  auto searchWithout = [&](int e) {
    steps.assign(1, ~e);
    bestSteps.clear();
    found = false;
    const int a = graph.edges[e].u, b = graph.edges[e].v;
    search({graph.ports[a].isVirtual ? -1 : a, graph.ports[b].isVirtual ? -1 : b}, 0);
  };
  auto apply = [&](const std::vector<int>& move) {
    for (int step : move) step >= 0 ? add(step) : remove(~step);
  };
  auto chosenNow = [&]() {
    std::vector<int> chosen = chosenList;
    std::sort(chosen.begin(), chosen.end());
    return chosen;
  };

  // Descent on the weight from a conflict-free matching: an edge taken out and its ports covered
  // again by the lightest conflict-free path, kept when lighter; passes until none is. With a stall
  // limit, for at most twice that long: the matching it returns is awaited (CBC restarts from it).
  auto improve = [&](std::vector<int> chosen) {
    std::fill(tabuUntil.begin(), tabuUntil.end(), -1);
    const double until = std::min(seconds, since(begin) + 2.0 * stallSeconds);
    for (bool better = true; better && since(begin) < until;) {
      better = false;
      for (int e : chosen) {
        if (!in[e] || graph.edges[e].fixed) continue;
        const double current = weight;
        remove(e);
        const long saved = tabuUntil[e];
        tabuUntil[e] = std::numeric_limits<long>::max();
        searchWithout(e);
        tabuUntil[e] = saved;
        add(e);
        if (!found || bestViolations != 0 || bestWeight >= current - 1e-9) continue;
        apply(bestSteps);
        if (completesNoGood(graph, chosenNow())) {  // undo
          for (auto it = bestSteps.rbegin(); it != bestSteps.rend(); ++it) *it >= 0 ? remove(*it) : add(~*it);
          continue;
        }
        better = true;
      }
      chosen = chosenNow();
    }
    return chosen;
  };
  // Real ports the start leaves uncovered (a hint whose forbidden edges were taken out) are covered
  // first, each along the path that violates the fewest pairs.
  for (size_t p = 0; p < nPorts; ++p) {
    if (mateEdge[p] >= 0 || graph.ports[p].isVirtual) continue;
    steps.clear();
    bestSteps.clear();
    found = false;
    search({int(p), -1}, 0);
    if (!found) return {};
    apply(bestSteps);
  }
  std::mt19937 random(seed);
  long fewest = violations, lastGain = 0;  // the fewest violated pairs so far, and since which move
  double lastGainSeconds = since(begin);
  for (double now = lastGainSeconds; now < seconds && now - lastGainSeconds < stallSeconds; now = since(begin)) {
    if (violations == 0) {
      const std::vector<int> chosen = chosenNow();
      if (!completesNoGood(graph, chosen)) return improve(chosen);
    }
    if ((++iteration & 63) == 0) context.checkCancelled();
    std::vector<int> candidates;  // chosen edges in a violated pair, or else in a complete no-good
    for (int e : chosenList)
      if (!graph.edges[e].fixed && hits[e] > 0) candidates.push_back(e);
    std::sort(candidates.begin(), candidates.end());  // the random pick independent of the list's order
    if (violations == 0)
      for (const auto& set : graph.noGoods)
        if (!set.empty() && std::all_of(set.begin(), set.end(), [&](int f) { return in[f] != 0; }))
          for (int f : set)
            if (!graph.edges[f].fixed) candidates.push_back(f);
    if (candidates.empty()) break;
    const int e = candidates[random() % candidates.size()];
    // Stuck at a few violated pairs (Armadillo: 1-2 after 3000 moves, from every start): every
    // fourth move searches paths of up to 6 new edges, 4 candidates per port.
    const bool deep = violations <= 4 && iteration - lastGain > 200 && (iteration & 3) == 0;
    maxAdded = deep ? 6 : 4;
    branching = deep ? 4 : 6;
    remove(e);
    tabuUntil[e] = iteration + tenure + long(random() % (2 * tenure));
    searchWithout(e);
    for (size_t k = 1; k < bestSteps.size(); ++k) {  // its first step, taking e out, is done
      const int step = bestSteps[k];
      if (step >= 0) {
        add(step);
      } else {
        remove(~step);
        tabuUntil[~step] = iteration + tenure + long(random() % (2 * tenure));
      }
    }
    if (!found) add(e);  // no way round it: e goes back
    if (violations < fewest) {
      fewest = violations;
      lastGain = iteration;
      lastGainSeconds = since(begin);
    }
  }
  return {};
}
}  // namespace

namespace {
/// Work on a helper thread with its own cancellation flag: take() (or the destructor, on every
/// other way out of the caller) stops it and waits for it. Any exception ends the work with an
/// empty result: this is a heuristic beside the solve, never a reason for it to fail.
class BackgroundRepair {
 public:
  explicit BackgroundRepair(std::function<std::vector<int>(const Context&)> work) {
    try {
      thread_ = std::thread([this, work = std::move(work)] {
        try {
          Context helper;
          helper.cancel = &stop_;
          result_ = work(helper);
          if (!result_.empty()) found_ = true;
        } catch (...) {
          result_.clear();
        }
      });
    } catch (const std::system_error&) {  // no thread to be had: no repair (found() stays false)
    }
  }
  ~BackgroundRepair() { stop(); }
  /// Set once the work has returned a non-empty result.
  const std::atomic<bool>* found() const { return &found_; }
  BackgroundRepair(const BackgroundRepair&) = delete;
  BackgroundRepair& operator=(const BackgroundRepair&) = delete;
  /// The result; `wait`: let the work finish (it has its own time limit) instead of stopping it.
  std::vector<int> take(bool wait) {
    if (!wait) stop_ = true;
    if (thread_.joinable()) thread_.join();
    return std::move(result_);
  }

 private:
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  std::atomic<bool> stop_{false}, found_{false};
  std::vector<int> result_;
  std::thread thread_;  // started in the constructor's body, once the members it uses exist
};

/// A row x(E(S)) <= (|S| - 1) / 2 for every connected component S of the fractional edges with an
/// odd number of ports that x violates (a blossom inequality: it holds for every matching).
std::vector<detail::MatchingRelaxation::Row> oddSetRows(const MatchingGraph& graph, const double* x) {
  const int n = int(graph.ports.size());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int p) {
    while (parent[p] != p) p = parent[p] = parent[parent[p]];
    return p;
  };
  auto fractional = [](double v) { return v > 1e-7 && v < 1.0 - 1e-7; };
  for (size_t e = 0; e < graph.edges.size(); ++e)
    if (fractional(x[e])) parent[root(graph.edges[e].u)] = root(graph.edges[e].v);
  std::vector<int> size(n, 0);
  std::vector<double> inside(n, 0.0);
  std::vector<std::vector<int>> edges(n);
  for (int p = 0; p < n; ++p) ++size[root(p)];
  for (size_t e = 0; e < graph.edges.size(); ++e) {
    const int r = root(graph.edges[e].u);
    if (r != root(graph.edges[e].v) || size[r] < 3) continue;
    inside[r] += x[e];
    edges[r].push_back(int(e));
  }
  std::vector<detail::MatchingRelaxation::Row> rows;
  for (int r = 0; r < n; ++r) {
    if (root(r) != r || size[r] % 2 == 0 || size[r] < 3) continue;
    const double upper = double(size[r] - 1) / 2.0;
    if (inside[r] <= upper + 1e-6) continue;
    rows.push_back({std::move(edges[r]), upper});
  }
  return rows;
}
}  // namespace

std::vector<int> splitPortsSharedByFixedEdges(MatchingGraph& graph) {
  std::vector<char> fixedAt(graph.ports.size(), 0);
  std::vector<int> shared;
  for (auto& edge : graph.edges) {
    if (!edge.fixed) continue;
    for (int* end : {&edge.u, &edge.v}) {
      const int p = *end;
      if (!fixedAt[size_t(p)]) {
        fixedAt[size_t(p)] = 1;
        continue;
      }
      shared.push_back(p);
      const MatchingGraph::Port copy = graph.ports[size_t(p)];
      graph.ports.push_back(copy);
      fixedAt.push_back(1);
      *end = int(graph.ports.size()) - 1;
    }
  }
  std::sort(shared.begin(), shared.end());
  shared.erase(std::unique(shared.begin(), shared.end()), shared.end());
  return shared;
}

std::vector<int> portsToLeaveOpen(const MatchingGraph& graph, double alpha) {
  graph.validate();
  std::vector<int> portUse(graph.ports.size(), 0);
  for (const auto& edge : graph.edges)
    if (edge.fixed && (++portUse[edge.u] > 1 || ++portUse[edge.v] > 1)) return {};  // fixed edges that share a port
  // Each port left open costs more than any matching: the optimum leaves the fewest open, and of
  // those sets the one whose matching is cheapest. Weights on 2^20 steps keep the sums in range
  // (2^20 x (edges + 1) per open port, at most one per port).
  const size_t nEdges = graph.edges.size();
  std::vector<double> weights(nEdges);
  double maxWeight = 0.0;
  for (size_t e = 0; e < nEdges; ++e) {
    weights[e] = graph.edgeWeight(e, alpha);
    maxWeight = std::max(maxWeight, std::abs(weights[e]));
  }
  const double scale = maxWeight > 0 ? std::ldexp(1.0, 20) / maxWeight : 1.0;
  std::vector<long long> intWeights(nEdges);
  for (size_t e = 0; e < nEdges; ++e) intWeights[e] = std::llround(weights[e] * scale);
  const long long openCost = (1LL << 20) * (static_cast<long long>(nEdges) + 1);
  const std::vector<char> excluded(nEdges, 0);
  BlossomResult solved = blossomMatching(graph, intWeights, excluded, &openCost);
  std::sort(solved.openPorts.begin(), solved.openPorts.end());
  return solved.openPorts;
}

MatchingResult solveMatching(const MatchingGraph& graph, const MatchingOptions& options, const Context& context) {
  const auto start = Clock::now();
  graph.validate();
  if (!(options.timeLimit > 0)) throw InputError("matching time limit must be positive");
  if (!(options.alpha >= 0) || !(options.alpha <= MatchingOptions::kMaxAlpha))
    throw InputError("alpha must be in [0, 1e6], got " + numberText(options.alpha));
  MatchingResult result;
  std::set<std::pair<int, int>> addedPair;  // conflict pairs whose rows are in the integer program
  auto finish = [&](MatchingStatus status) {
    result.status = status;
    result.conflictRowPairs.clear();
    for (const auto& [a, b] : addedPair) result.conflictRowPairs.push_back({a, b});
    std::sort(result.chosen.begin(), result.chosen.end());
    result.objective = matchingObjective(graph, result.chosen, options.alpha);
    result.timeS = since(start);
    return result;
  };

  const size_t nEdges = graph.edges.size();
  std::vector<double> weights(nEdges);
  double maxWeight = 0.0;
  for (size_t e = 0; e < nEdges; ++e) {
    weights[e] = graph.edgeWeight(e, options.alpha);
    maxWeight = std::max(maxWeight, std::abs(weights[e]));
  }
  // Integer weights for the blossom algorithm (2^30 steps over the weight range).
  const double scale = maxWeight > 0 ? std::ldexp(1.0, 30) / maxWeight : 1.0;
  std::vector<long long> intWeights(nEdges);
  for (size_t e = 0; e < nEdges; ++e) intWeights[e] = std::llround(weights[e] * scale);

  const ConflictIndex conflicts(graph);
  // Fixed edges must be compatible with each other.
  {
    std::vector<int> fixed, portUse(graph.ports.size(), -1);
    for (size_t e = 0; e < nEdges; ++e)
      if (graph.edges[e].fixed) {
        for (int p : {graph.edges[e].u, graph.edges[e].v}) {
          if (portUse[p] >= 0) {
            result.message = "fixed edges " + std::to_string(portUse[p]) + " and " + std::to_string(e) + " share " +
                             describePort(graph, p);
            result.unmatchablePorts = {p};
            return finish(MatchingStatus::Infeasible);
          }
          portUse[p] = int(e);
        }
        fixed.push_back(int(e));
      }
    auto bad = conflicts.violated(fixed);
    if (!bad.empty()) {
      result.message = "fixed edges " + std::to_string(bad[0][0]) + " and " + std::to_string(bad[0][1]) + " conflict";
      return finish(MatchingStatus::Infeasible);
    }
  }

  std::vector<char> excluded(nEdges, 0);
  BlossomResult first = blossomMatching(graph, intWeights, excluded);
  context.checkCancelled();
  if (!first.perfect) {
    result.unmatchablePorts = first.unmatchablePorts;
    std::ostringstream s;
    s << "no perfect matching exists: " << first.unmatchablePorts.size() << " ports cannot all be matched";
    for (size_t k = 0; k < std::min<size_t>(5, first.unmatchablePorts.size()); ++k)
      s << (k ? ", " : ": ") << describePort(graph, first.unmatchablePorts[k]);
    result.message = s.str();
    return finish(MatchingStatus::Infeasible);
  }
  result.lowerBound = matchingObjective(graph, first.chosen, options.alpha);
  auto violatesNoGood = [&](const std::vector<int>& chosen) { return completesNoGood(graph, chosen); };
  auto violated = conflicts.violated(first.chosen);
  if (violated.empty() && !violatesNoGood(first.chosen)) {
    result.chosen = first.chosen;
    result.message = "blossom solution has no conflict";
    return finish(MatchingStatus::Optimal);
  }

  // Cheap incumbent: forbid the heavier edge of every violated pair and re-run the blossom.
  std::vector<std::vector<int>> cliques;
  std::vector<char> incumbent;
  double incumbentObjective = 0.0;
  auto addCliques = [&](const std::vector<std::array<int, 2>>& pairs) {
    for (auto [a, b] : pairs) {
      if (since(start) > options.timeLimit) return;  // (a dense graph: see addNeighbourhoods)
      if (addedPair.insert(std::minmax(a, b)).second) cliques.push_back(conflicts.clique(a, b));
    }
  };
  // The whole conflict neighbourhood of each edge in a violated pair: fewer rounds (each one a full
  // CBC solve) for a somewhat larger program. Only within the time limit: on a dense graph (a
  // flattened cup: 10,760 edges with 7 million conflicts, 1,300 per edge) these cliques alone took
  // minutes.
  auto addNeighbourhoods = [&](const std::vector<std::array<int, 2>>& pairs) {
    for (auto [a, b] : pairs)
      for (int e : {a, b})
        for (int n : conflicts.neighbours[e]) {
          if (since(start) > options.timeLimit) return;
          if (addedPair.insert(std::minmax(e, n)).second) cliques.push_back(conflicts.clique(std::min(e, n), std::max(e, n)));
        }
  };
  addCliques(violated);
  addNeighbourhoods(violated);
  {  // a previous solve's rows, as far as they are conflicts of this graph
    std::vector<std::array<int, 2>> seeded;
    for (const auto& [a, b] : options.initialConflictRows)
      if (a >= 0 && b >= 0 && size_t(a) < nEdges && size_t(b) < nEdges && a != b && conflicts.conflict(a, b))
        seeded.push_back({a, b});
    addCliques(seeded);
  }
  // A re-solve (separatrices rejected, a no-good added, another alpha) is usually a few swaps away
  // from its hint: the local search from the hint without its forbidden edges, for a moment, before
  // the blossom repairs below (each a blossom solve: on Dragon they used up a short re-solve's time).
  // (A hint that is still a solution, e.g. after only alpha changed, is taken as it is, below.)
  if (!options.hint.empty() && !checkMatching(graph, options.hint).empty()) {
    std::vector<int> kept;
    std::vector<char> portUsed(graph.ports.size(), 0), isKept(nEdges, 0);
    for (int e : options.hint)
      if (e >= 0 && size_t(e) < nEdges && !graph.edges[e].forbidden && !portUsed[graph.edges[e].u] &&
          !portUsed[graph.edges[e].v]) {
        portUsed[graph.edges[e].u] = portUsed[graph.edges[e].v] = 1;
        isKept[e] = 1;
        kept.push_back(e);
      }
    bool fixedKept = true;
    for (size_t e = 0; e < nEdges; ++e) fixedKept = fixedKept && (!graph.edges[e].fixed || isKept[e]);
    const double budget = std::min(0.5, 0.5 * (options.timeLimit - since(start)));
    if (fixedKept && budget > 0) {
      const std::vector<int> repaired = repairConflictsWith(graph, conflicts, weights, kept, budget, context);
      if (!repaired.empty()) {
        incumbent = indicator(nEdges, repaired);
        incumbentObjective = matchingObjective(graph, repaired, options.alpha);
      }
    }
  }
  {
    auto pairs = violated;
    for (int iteration = 0; iteration < 30 && !pairs.empty() && incumbent.empty() && since(start) < options.timeLimit;
         ++iteration) {
      for (auto [a, b] : pairs) {
        int drop = weights[a] >= weights[b] ? a : b;
        if (graph.edges[drop].fixed) drop = drop == a ? b : a;
        excluded[drop] = 1;
      }
      BlossomResult repaired = blossomMatching(graph, intWeights, excluded);
      if (!repaired.perfect) break;
      pairs = conflicts.violated(repaired.chosen);
      if (pairs.empty() && !violatesNoGood(repaired.chosen)) {
        incumbent = indicator(nEdges, repaired.chosen);
        incumbentObjective = matchingObjective(graph, repaired.chosen, options.alpha);
      } else {
        addCliques(pairs);
      }
      context.checkCancelled();
    }
  }

  if (!options.hint.empty()) {  // still a solution (e.g. only alpha changed): a start as it is
    std::vector<int> hint = options.hint;
    std::sort(hint.begin(), hint.end());
    const bool inRange = std::all_of(hint.begin(), hint.end(), [&](int e) { return e >= 0 && size_t(e) < nEdges; });
    if (inRange && checkMatching(graph, hint).empty() && !violatesNoGood(hint)) {
      const double objective = matchingObjective(graph, hint, options.alpha);
      if (incumbent.empty() || objective < incumbentObjective) {
        incumbent = indicator(nEdges, hint);
        incumbentObjective = objective;
      }
    }
  }
  // No incumbent yet: repair the hint in the neighbourhood of what changed (its edges that are
  // forbidden now or complete a no-good, and uncovered ports), keeping the rest of it fixed; the
  // neighbourhood grows until that small program has a conflict-free solution.
  if (incumbent.empty() && !options.hint.empty()) {
    std::vector<char> keep(nEdges, 0), portCovered(graph.ports.size(), 0);
    for (int e : options.hint)
      if (e >= 0 && size_t(e) < nEdges && !graph.edges[e].forbidden) keep[e] = 1;
    for (const auto& set : graph.noGoods)
      if (!set.empty() && std::all_of(set.begin(), set.end(), [&](int e) { return keep[e] != 0; }))
        for (int e : set) keep[e] = 0;
    const std::vector<std::vector<int>>& portEdges = conflicts.portEdges;
    for (size_t e = 0; e < nEdges; ++e)
      if (keep[e]) portCovered[graph.edges[e].u] = portCovered[graph.edges[e].v] = 1;
    std::vector<int> seeds;
    for (size_t p = 0; p < graph.ports.size(); ++p)
      if (!portCovered[p] && !graph.ports[p].isVirtual) seeds.push_back(int(p));
    for (int depth = 2; depth <= 16 && !seeds.empty() && incumbent.empty(); depth *= 2) {
      const double budget = std::min(2.0, 0.1 * (options.timeLimit - since(start)));  // a start, not the solve
      if (budget <= 0.05) break;
      std::vector<int> hops(graph.ports.size(), -1);
      std::vector<int> queue = seeds;
      for (int p : seeds) hops[p] = 0;
      for (size_t k = 0; k < queue.size(); ++k) {
        const int p = queue[k];
        if (hops[p] >= depth) continue;
        for (int e : portEdges[p])
          for (int q : {graph.edges[e].u, graph.edges[e].v})
            if (!graph.edges[e].forbidden && hops[q] < 0) {
              hops[q] = hops[p] + 1;
              queue.push_back(q);
            }
      }
      MatchingGraph local = graph;
      for (size_t e = 0; e < nEdges; ++e)
        if (keep[e] && hops[graph.edges[e].u] < 0 && hops[graph.edges[e].v] < 0) local.edges[e].fixed = true;
      MatchingOptions localOptions;
      localOptions.alpha = options.alpha;
      localOptions.timeLimit = budget;
      const MatchingResult repaired = solveMatching(local, localOptions, context);
      if (!repaired.chosen.empty()) {
        incumbent = indicator(nEdges, repaired.chosen);
        incumbentObjective = matchingObjective(graph, repaired.chosen, options.alpha);
      }
    }
  }

  // Linear relaxation first (milliseconds a solve): an integral optimum that violates no conflict
  // is the program's optimum, with no branch and bound; one that violates conflicts gets their rows
  // (as a CBC round would) and is re-solved from the last basis. Odd-set rows cut off the
  // half-integral odd cycles that keep a matching relaxation fractional. A fractional optimum ends
  // this: CBC then starts with the same conflict rows it would have had.
  detail::MatchingRelaxation relaxation(graph, weights);
  size_t rowsInRelaxation = 0;
  {
    std::vector<double> x;
    double objective = 0.0;
    const int maxLinearRounds = 50;
    for (int round = 0; round < maxLinearRounds && since(start) < options.timeLimit; ++round) {
      relaxation.addCliques({cliques.begin() + long(rowsInRelaxation), cliques.end()});
      rowsInRelaxation = cliques.size();
      // (With its deadline: on a flattened mesh's dense graph one simplex ran for minutes.)
      const auto deadline = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.timeLimit));
      const auto status = relaxation.solve(x, objective, context.cancel, deadline);
      ++result.linearRounds;
      context.checkCancelled();
      if (status == detail::MatchingRelaxation::Status::Infeasible) {
        result.conflictRows = int(cliques.size());
        result.message = "no conflict-free perfect matching exists (the linear relaxation is infeasible)";
        return finish(MatchingStatus::Infeasible);
      }
      if (status != detail::MatchingRelaxation::Status::Optimal) break;
      result.lowerBound = std::max(result.lowerBound, objective);
      const auto oddSets = oddSetRows(graph, x.data());
      for (const auto& row : oddSets) relaxation.addRow(row.edges, row.upper);
      if (!oddSets.empty()) continue;
      const bool integral = std::all_of(x.begin(), x.end(), [](double v) { return v < 1e-7 || v > 1.0 - 1e-7; });
      if (!integral) break;
      std::vector<char> chosenIndicator(nEdges, 0);
      for (size_t e = 0; e < nEdges; ++e) chosenIndicator[e] = x[e] > 0.5;
      const std::vector<int> chosen = chosenFrom(chosenIndicator);
      const auto pairs = conflicts.violated(chosen);
      if (!pairs.empty()) {
        addCliques(pairs);
        addNeighbourhoods(pairs);
        continue;
      }
      result.chosen = chosen;
      result.conflictRows = int(cliques.size());
      result.lowerBound = matchingObjective(graph, result.chosen, options.alpha);
      result.message = "optimal linear relaxation after " + std::to_string(result.linearRounds) + " rounds";
      return finish(MatchingStatus::Optimal);
    }
  }

  // Conflict pairs the point x violates (x_a + x_b > 1), each grown to a clique (the ones new to the
  // program are kept for later rounds), and odd-set rows: inside CBC's search too they close much
  // of the gap (Elk 4.3 -> 1.8 s, Hand 19.7 -> 14.1 s).
  const detail::MatchingRelaxation::RowSeparator separateConflicts = [&](const double* x) {
    std::vector<detail::MatchingRelaxation::Row> rows;
    for (size_t a = 0; a < nEdges; ++a) {
      if (x[a] <= 0.5) continue;
      for (int b : conflicts.neighbours[a])
        if (x[a] + x[b] > 1.0 + 1e-6 && (x[b] <= 0.5 || int(a) < b)) {
          if (!rows.empty() && since(start) > options.timeLimit) break;  // (the search stops at the limit)
          const int lo = std::min(int(a), b), hi = std::max(int(a), b);
          rows.push_back({conflicts.clique(lo, hi), 1.0});
          addCliques({{lo, hi}});
        }
    }
    for (auto& row : oddSetRows(graph, x)) rows.push_back(std::move(row));
    return rows;
  };
  // Conflict rows inside CBC's search (lazy rows) and, should its solution still violate some,
  // rounds: add the violated conflicts, solve again. Its objective is a lower bound all the same: every
  // row it used holds for conflict-free matchings. The first search is without strong branching,
  // for a short time: most programs are solved so in a fraction of the time (Fertility at alpha 2:
  // 1.27 -> 0.30 s, at 50: 0.78 -> 0.11 s, Kitten at 50: 0.86 -> 0.31 s); the hard ones (Elk, Hand,
  // Armadillo quad) need strong branching and get it, with the rows and the incumbent it found.
  bool strongBranching = false;
  std::unique_ptr<BackgroundRepair> background;  // stopped and joined on every way out
  const double quickSeconds = std::min(1.0, 0.05 * options.timeLimit);
  detail::MatchingRelaxation::NearOptimalStop nearOptimal;
  nearOptimal.gap = options.nearOptimalGap;
  nearOptimal.from = start + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(std::max(0.0, options.nearOptimalAfterSeconds)));
  auto startLocalSearch = [&]() {
    // Still no conflict-free start: on the second core while CBC searches on, the Lagrangian
    // heuristic's matchings, each time one violates fewer pairs, go to the local search, which
    // goes on as long as it gains (Stanford Bunny, Armadillo: CBC alone found none in 20 s; this
    // finds one in 0.1-7 s), and CBC is started again from what it finds. Run before CBC
    // instead, it took time that CBC needs on others (Hand: 13-25 s to its optimum).
    const double seconds = options.timeLimit - since(start);
    std::vector<int> hint = options.hint;
    std::sort(hint.begin(), hint.end());
    if (!structurallyPerfect(graph, hint)) hint.clear();  // e.g. an edge of it is forbidden now
    background = std::make_unique<BackgroundRepair>([&graph, &conflicts, &weights, seconds, hint,
                                                     alpha = options.alpha](const Context& helper) {
      const auto begin = Clock::now();
      std::vector<int> repaired;
      // A re-solve's hint (the last solution, e.g. before a no-good was added) is the nearest start.
      if (!hint.empty()) repaired = repairConflictsWith(graph, conflicts, weights, hint, 1.0, helper);
      if (!repaired.empty()) return repaired;
      const FewestConflicts best =
          fewestConflicts(graph, conflicts, weights, alpha, seconds, helper, [&](const std::vector<int>& from) {
            // Each search goes on while it gains (but stops 1 s after its last gain).
            repaired = repairConflictsWith(graph, conflicts, weights, from, seconds - since(begin), helper,
                                           12345u, 1.0);
            return !repaired.empty();
          });
      // The heuristic's iterations are over: new searches, each from its best matching with
      // other random choices, until one succeeds or the time is up.
      for (unsigned seed = 1; repaired.empty() && !best.chosen.empty() && since(begin) < seconds; ++seed)
        repaired = repairConflictsWith(graph, conflicts, weights, best.chosen, seconds - since(begin), helper, seed,
                                       2.0);
      return repaired;
    });
  };
  while (true) {
    const double remaining = options.timeLimit - since(start);
    if (remaining <= 0) break;
    relaxation.addCliques({cliques.begin() + long(rowsInRelaxation), cliques.end()});
    rowsInRelaxation = cliques.size();
    const double seconds = strongBranching ? remaining : std::min(remaining, quickSeconds);
    detail::IntegerProgramResult round =
        relaxation.solveInteger(incumbent.empty() ? nullptr : &incumbent, seconds, separateConflicts, strongBranching,
                                context.cancel, background ? background->found() : nullptr, &nearOptimal);
    ++result.rounds;
    if (!round.retriedAfterCheck.empty()) result.retriedLibraryCheck = round.retriedAfterCheck;
    if (!round.failedCheck.empty()) {
      // A check inside COIN-OR failed (in this search or in the relaxation before it): COIN-OR is
      // not called again, and the local search's matching (started now if it was not running)
      // stands for the search's.
      result.failedLibraryCheck = round.failedCheck;
      if (incumbent.empty() && !background) startLocalSearch();
      break;
    }
    if (round.lpStopped) ++result.roundsWithLpStopped;
    result.conflictRows = int(cliques.size());
    context.checkCancelled();
    if (round.interrupted) {
      // The local search found a conflict-free matching: CBC starts again from it (or from its own
      // solution, if that is conflict-free and better), with the rows it has found so far.
      incumbent = indicator(nEdges, background->take(/*wait=*/true));
      incumbentObjective = matchingObjective(graph, chosenFrom(incumbent), options.alpha);
      result.localSearchFound = true;
      if (round.solved && conflicts.violated(chosenFrom(round.x)).empty() && round.objective < incumbentObjective) {
        incumbent = round.x;
        incumbentObjective = round.objective;
        result.localSearchFound = false;
      }
      background.reset();
      continue;
    }
    if (round.provenInfeasible) {
      result.message = "no conflict-free perfect matching exists";
      return finish(MatchingStatus::Infeasible);
    }
    if (round.nearOptimal && round.solved) {
      // Conflict-free (the stop checked its rows) and within the gap of the bound: taken, unless the
      // local search's matching is better still.
      if (incumbent.empty() || round.objective <= incumbentObjective) {
        incumbent = round.x;
        incumbentObjective = round.objective;
      }
      result.chosen = chosenFrom(incumbent);
      result.lowerBound = std::max(result.lowerBound, round.bound);
      const double gap = (incumbentObjective - result.lowerBound) / std::max(std::abs(incumbentObjective), 1e-9);
      if (gap <= 1e-9) {
        result.lowerBound = incumbentObjective;
        result.message = "optimal after " + std::to_string(result.rounds) + " integer-program rounds";
        return finish(MatchingStatus::Optimal);
      }
      char percent[32];
      std::snprintf(percent, sizeof percent, "%.2f", 100.0 * gap);
      result.message = std::string("within ") + percent + " % of the optimum (its proven lower bound) after " +
                       std::to_string(result.rounds) + " integer-program rounds; the search stopped there";
      return finish(MatchingStatus::NearOptimal);
    }
    if (!round.provenOptimal && !strongBranching && since(start) < options.timeLimit) {
      strongBranching = true;  // the quick search ran out of its time: keep what it found, go on
      if (round.solved && conflicts.violated(chosenFrom(round.x)).empty() &&
          (incumbent.empty() || round.objective < incumbentObjective)) {
        incumbent = round.x;
        incumbentObjective = round.objective;
      }
      if (incumbent.empty() && !background) startLocalSearch();
      continue;
    }
    if (!round.solved) break;
    const double bound = round.provenOptimal ? round.objective : round.bound;
    result.lowerBound = std::max(result.lowerBound, bound);
    const std::vector<int> roundChosen = chosenFrom(round.x);
    auto pairs = conflicts.violated(roundChosen);
    if (pairs.empty()) {
      if (incumbent.empty() || round.objective <= incumbentObjective) {
        incumbent = round.x;
        incumbentObjective = round.objective;
      }
      if (round.provenOptimal) {
        result.chosen = chosenFrom(incumbent);
        result.lowerBound = incumbentObjective;
        result.message = "optimal after " + std::to_string(result.rounds) + " integer-program rounds";
        return finish(MatchingStatus::Optimal);
      }
      break;  // time limit inside CBC with a conflict-free incumbent
    }
    addCliques(pairs);
    addNeighbourhoods(pairs);
  }
  if (background && incumbent.empty()) {  // CBC stopped without a solution: the local search may have one
    const std::vector<int> repaired = background->take(/*wait=*/true);
    if (!repaired.empty()) {
      incumbent = indicator(nEdges, repaired);
      incumbentObjective = matchingObjective(graph, repaired, options.alpha);
      result.localSearchFound = true;
    }
  }
  const std::string failed = result.failedLibraryCheck.empty() ? std::string() :
      "a check inside the integer-program solver (COIN-OR) failed (" + result.failedLibraryCheck + "); ";
  if (!incumbent.empty()) {
    result.chosen = chosenFrom(incumbent);
    result.message = failed.empty() ? "time limit reached; best conflict-free solution returned"
                                    : failed + "the best conflict-free matching found without it is returned";
    return finish(MatchingStatus::TimeLimit);
  }
  result.message = failed.empty() ? "time limit reached before a conflict-free perfect matching was found"
                                  : failed + "no conflict-free perfect matching was found without it";
  return finish(MatchingStatus::TimeLimit);
}


std::vector<int> detail::repairConflicts(const MatchingGraph& graph, const std::vector<int>& start, double alpha,
                                         double seconds, const Context& context) {
  graph.validate();
  std::vector<double> weights(graph.edges.size());
  for (size_t e = 0; e < graph.edges.size(); ++e) weights[e] = graph.edgeWeight(e, alpha);
  if (!structurallyPerfect(graph, start))
    throw InputError("the start of the conflict repair is not a perfect matching: " + checkMatching(graph, start));
  return repairConflictsWith(graph, ConflictIndex(graph), weights, start, seconds, context);
}

MatchingResult solveMatchingFewestConflicts(const MatchingGraph& graph, const MatchingOptions& options,
                                            const Context& context, size_t* violatedConflicts) {
  const auto start = Clock::now();
  graph.validate();
  MatchingResult result;
  std::vector<double> weights(graph.edges.size());
  for (size_t e = 0; e < graph.edges.size(); ++e) weights[e] = graph.edgeWeight(e, options.alpha);
  const ConflictIndex conflicts(graph);
  // Stopped 100 steps after the last gain: Elk's graph (proven to have no conflict-free matching)
  // had its fewest, 1 pair, at step 58 and spent 2.2 s on 340 more steps.
  FewestConflicts best =
      fewestConflicts(graph, conflicts, weights, options.alpha, options.timeLimit, context, {}, 100);
  result.chosen = best.chosen;
  result.unmatchablePorts = best.unmatchablePorts;
  result.heuristicSteps = best.steps;
  result.status = result.chosen.empty() ? MatchingStatus::Infeasible : MatchingStatus::Feasible;
  result.objective = matchingObjective(graph, result.chosen, options.alpha);
  result.message = result.chosen.empty() ? "no perfect matching exists"
                                         : std::to_string(best.violations) + " conflicts violated (fewest found)";
  if (violatedConflicts) *violatedConflicts = best.violations;
  result.timeS = since(start);
  return result;
}

nlohmann::json graphToJson(const MatchingGraph& graph) {
  nlohmann::json ports = nlohmann::json::array(), edges = nlohmann::json::array(),
                 conflicts = nlohmann::json::array();
  for (const auto& p : graph.ports) ports.push_back({{"virtual", p.isVirtual}, {"vertex", p.vertex}, {"index", p.index}});
  for (const auto& e : graph.edges) {
    nlohmann::json edge = {{"ports", {e.u, e.v}}, {"l_base", e.lBase}, {"l_height", e.lHeight}, {"fixed", e.fixed}};
    if (e.weight >= 0) edge["weight"] = e.weight;
    if (e.forbidden) edge["forbidden"] = true;
    edges.push_back(edge);
  }
  for (const auto& c : graph.conflicts) conflicts.push_back({c[0], c[1]});
  return {{"format", "quadmatch-graph-1"}, {"ports", ports}, {"edges", edges}, {"conflicts", conflicts}};
}

MatchingGraph graphFromJson(const nlohmann::json& json) {
  MatchingGraph graph;
  try {
    if (json.value("format", "") != "quadmatch-graph-1")
      throw InputError("graph JSON must have \"format\": \"quadmatch-graph-1\"");
    for (const auto& p : json.at("ports")) {
      MatchingGraph::Port port;
      port.isVirtual = p.value("virtual", false);
      port.vertex = p.value("vertex", -1);
      port.index = p.value("index", -1);
      graph.ports.push_back(port);
    }
    for (const auto& e : json.at("edges")) {
      MatchingGraph::Edge edge;
      edge.u = e.at("ports").at(0).get<int>();
      edge.v = e.at("ports").at(1).get<int>();
      edge.lBase = e.value("l_base", 0.0);
      edge.lHeight = e.value("l_height", 0.0);
      edge.fixed = e.value("fixed", false);
      edge.weight = e.value("weight", -1.0);
      edge.forbidden = e.value("forbidden", false);
      graph.edges.push_back(edge);
    }
    for (const auto& c : json.value("conflicts", nlohmann::json::array()))
      graph.conflicts.push_back({c.at(0).get<int>(), c.at(1).get<int>()});
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("graph JSON is malformed: ") + e.what());
  }
  graph.validate();
  return graph;
}

MatchingGraph readGraphFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open graph file '" + path + "'");
  nlohmann::json json;
  try {
    in >> json;
  } catch (const nlohmann::json::exception& e) {
    throw InputError("cannot parse graph file '" + path + "' as JSON: " + e.what());
  }
  return graphFromJson(json);
}

nlohmann::json matchingStats(const MatchingResult& result) {
  return {{"status", matchingStatusName(result.status)},
          {"objective", result.objective},
          {"lower_bound", result.lowerBound},
          {"chosen_edges", result.chosen.size()},
          {"rounds", result.rounds},
          {"linear_rounds", result.linearRounds},
          {"conflict_rows", result.conflictRows},
          {"local_search_found", result.localSearchFound},
          {"failed_library_check", result.failedLibraryCheck},
          {"retried_library_check", result.retriedLibraryCheck},
          {"rounds_with_lp_stopped", result.roundsWithLpStopped},
          {"heuristic_steps", result.heuristicSteps},
          {"unmatchable_ports", result.unmatchablePorts},
          {"message", result.message},
          {"time_s", result.timeS}};
}

}  // namespace quadmatch
