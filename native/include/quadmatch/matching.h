// Stage 4: minimum-weight perfect matching with conflict pairs (the paper's integer program P1):
// minimize sum w_e x_e with exactly one chosen edge per port, at most one per virtual port, at most
// one edge of each conflict pair, and fixed edges forced to 1. Independent of the geometry.
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "quadmatch/context.h"

namespace quadmatch {

struct MatchingGraph {
  struct Port {
    bool isVirtual = false;  ///< a boundary point: matched at most once
    int vertex = -1;         ///< singular vertex (informative; -1 if unknown)
    int index = -1;          ///< port number at that vertex (informative)
  };
  struct Edge {
    int u = -1, v = -1;       ///< port ids
    double lBase = 0.0;       ///< length of the longer leg
    double lHeight = 0.0;     ///< length of the shorter leg
    bool fixed = false;       ///< forced into the layout (a feature curve)
    double weight = -1.0;     ///< explicit weight; < 0 means lBase + alpha * lHeight
    bool forbidden = false;   ///< excluded from the solution (e.g. its straight line met a singularity)
  };
  std::vector<Port> ports;
  std::vector<Edge> edges;
  std::vector<std::array<int, 2>> conflicts;  ///< pairs of edge ids that must not both be chosen
  std::vector<std::vector<int>> noGoods;      ///< edge sets that must not all be chosen (e.g. a non-quad patch)

  /// The ports that are not virtual (singularity ports; a virtual one is a point on the boundary).
  size_t realPortCount() const {
    return size_t(std::count_if(ports.begin(), ports.end(), [](const Port& p) { return !p.isVirtual; }));
  }
  double edgeWeight(size_t e, double alpha) const {
    const Edge& edge = edges[e];
    return edge.weight >= 0 ? edge.weight : edge.lBase + alpha * edge.lHeight;
  }
  /// Throws InputError naming the first bad port, edge or conflict.
  void validate() const;
};

struct MatchingOptions {
  double alpha = 5.0;
  /// The largest alpha taken: it keeps the weights far below the 1e25 that CBC's simplex asserts
  /// (alpha 1e308 aborted in it); beyond 1e6 the base lengths no longer count anyway.
  static constexpr double kMaxAlpha = 1e6;
  double timeLimit = 60.0;  ///< wall-clock seconds for the whole solve
  /// Conflict pairs whose rows go into the integer program from the start (a previous solve's
  /// `conflictRowPairs`: a re-solve of the same graph then skips re-discovering them round by round).
  std::vector<std::array<int, 2>> initialConflictRows;
  /// A previous solution (edge ids), e.g. before an edge was forbidden or alpha changed: when no
  /// cheap incumbent is found, its edges far from what changed are kept and only the neighbourhood
  /// of the change is solved again, which gives the integer program a conflict-free start.
  std::vector<int> hint;
  /// A long search stops short of its proof: once nearOptimalAfterSeconds have passed, the first
  /// conflict-free incumbent within nearOptimalGap (relative) of the proven lower bound is taken
  /// (status NearOptimal). CBC closes the last fraction of a percent slowly: Dragon quad reached
  /// 0.3 % in 60 s, Cheese 0.15 %. A gap of 0 searches to the proof or the time limit.
  double nearOptimalGap = 0.01;
  double nearOptimalAfterSeconds = 5.0;
};

enum class MatchingStatus { Optimal, Feasible, Infeasible, TimeLimit, NearOptimal };
const char* matchingStatusName(MatchingStatus status);

struct MatchingResult {
  MatchingStatus status = MatchingStatus::Infeasible;
  std::vector<int> chosen;        ///< edge ids, sorted; empty when no feasible solution is known
  double objective = 0.0;         ///< of `chosen`
  double lowerBound = 0.0;        ///< proven lower bound of the optimum
  int rounds = 0;                 ///< integer-program solves (0: the blossom solution had no conflict)
  int roundsWithLpStopped = 0;    ///< of them, those whose simplex was stopped from inside (deadline, cancel, interrupt)
  int linearRounds = 0;           ///< linear-relaxation solves before (and instead of) those
  int conflictRows = 0;           ///< conflict rows added to the integer program
  std::vector<std::array<int, 2>> conflictRowPairs;  ///< the pairs those rows came from
  std::vector<int> unmatchablePorts;  ///< when infeasible: ports that some maximum matching leaves uncovered
  bool localSearchFound = false;  ///< CBC found no conflict-free start; the local search beside it did
  std::string failedLibraryCheck;  ///< a check inside COIN-OR failed (what); the rest of the solve did without it
  /// A check failed in a CBC search with its faster pricing (what); searched again with Dantzig's.
  std::string retriedLibraryCheck;
  int heuristicSteps = 0;         ///< blossom solves of the Lagrangian heuristic, when it gave the result
  std::string message;            ///< diagnosis for a user
  double timeS = 0.0;
};

/// Blossom first (optimal when it violates no conflict); otherwise lazy conflict rows with CBC,
/// warm-started from a repaired blossom solution, until no conflict is violated or time runs out.
/// When that start and a short search find no conflict-free solution, the local search
/// `detail::repairConflicts` looks for one on a second thread beside CBC; CBC goes on from it.
MatchingResult solveMatching(const MatchingGraph& graph, const MatchingOptions& options, const Context& context);

/// When no conflict-free perfect matching exists (or none is found in time): a perfect matching that
/// violates as few conflicts as a Lagrangian heuristic finds (subgradient steps on the violated
/// pairs' multipliers, each step one blossom solve, until 100 steps bring no fewer violated pairs);
/// `violatedConflicts` in the message and result.
MatchingResult solveMatchingFewestConflicts(const MatchingGraph& graph, const MatchingOptions& options,
                                            const Context& context, size_t* violatedConflicts = nullptr);

/// Fixed edges that share a port (two creases leaving a singularity in one direction of a
/// parameterization that folds there) can never all be chosen: each after the first gets its own
/// copy of the port (same vertex and index), so that all stay in the matching. Returns the shared
/// ports (ids before the split), sorted.
std::vector<int> splitPortsSharedByFixedEdges(MatchingGraph& graph);

/// When no perfect matching exists: the fewest ports whose leaving unmatched lets one exist (of such
/// sets, the one whose matching is cheapest, without the conflicts). Empty when a perfect matching
/// exists, or when fixed edges share a port (no port left open mends that).
std::vector<int> portsToLeaveOpen(const MatchingGraph& graph, double alpha);

/// Independent check of a solution: perfect on non-virtual ports, at most once on virtual ports,
/// conflict-free, fixed edges kept. Returns "" when valid, else what is wrong.
std::string checkMatching(const MatchingGraph& graph, const std::vector<int>& chosen);
double matchingObjective(const MatchingGraph& graph, const std::vector<int>& chosen, double alpha);

/// Graph dump format "quadmatch-graph-1" (docs/graph_format.md).
nlohmann::json graphToJson(const MatchingGraph& graph);
MatchingGraph graphFromJson(const nlohmann::json& json);
MatchingGraph readGraphFile(const std::string& path);
nlohmann::json matchingStats(const MatchingResult& result);

namespace detail {
/// The local search solveMatching runs beside CBC: from a perfect matching `start`
/// that may violate conflict pairs, a conflict-free perfect matching (no no-good complete), or an
/// empty vector when none is found within `seconds`. Throws InputError when `start` is not a
/// perfect matching of the graph.
std::vector<int> repairConflicts(const MatchingGraph& graph, const std::vector<int>& start, double alpha,
                                 double seconds, const Context& context);

struct IntegerProgramResult {
  bool solved = false;        ///< an integer solution was found
  bool provenOptimal = false;
  bool provenInfeasible = false;
  bool timeLimitReached = false;
  bool interrupted = false;   ///< stopped early by the interrupt flag
  bool nearOptimal = false;   ///< stopped with an incumbent within the gap of the bound (`nearOptimal` of solveInteger)
  bool lpStopped = false;     ///< a simplex inside the search was stopped (deadline, cancel, interrupt): nothing proven
  std::string failedCheck;    ///< a check inside COIN-OR failed (what): nothing found or proven; see MatchingRelaxation
  /// A check failed in the search with steepest-edge pricing (what); this is the one again with Dantzig's.
  std::string retriedAfterCheck;
  std::vector<char> x;        ///< per edge
  double objective = 0.0;
  double bound = 0.0;
};
/// The matching program's linear relaxation (Clp), kept across rounds of added conflict rows: each
/// re-solve starts from the last basis.
class MatchingRelaxation {
 public:
  enum class Status { Optimal, Infeasible, Failed };
  MatchingRelaxation(const MatchingGraph& graph, const std::vector<double>& weights);
  ~MatchingRelaxation();
  MatchingRelaxation(const MatchingRelaxation&) = delete;
  MatchingRelaxation& operator=(const MatchingRelaxation&) = delete;
  /// Rows sum x <= 1 over each clique.
  void addCliques(const std::vector<std::vector<int>>& cliques);
  /// Row sum x <= upper over the edges.
  void addRow(const std::vector<int>& edges, double upper);
  /// On Optimal: x per edge and the objective. Failed also when `cancel` (may be null) was set, or
  /// the deadline passed, before the simplex finished.
  Status solve(std::vector<double>& x, double& objective, const std::atomic<bool>* cancel = nullptr,
               std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max());
  /// A row sum x <= upper over the edges.
  struct Row {
    std::vector<int> edges;
    double upper = 1.0;
  };
  /// Rows that the point x, one value per edge, violates.
  using RowSeparator = std::function<std::vector<Row>(const double* x)>;
  /// CBC on these rows (conflict cliques and odd-set rows alike) with every edge integer, from a copy
  /// of the relaxation: the program itself stays linear for later rounds. `separate` is asked at
  /// CBC's nodes and integer solutions for rows the point violates, which join the search as cuts
  /// (lazy rows); a solution found by strong branching gets no cut pass, so the result may still
  /// violate some: the caller checks it.
  /// Without strong branching CBC's nodes are cheaper and every solution it takes gets the lazy
  /// rows; with it, hard programs need far fewer nodes.
  /// `cancel` and `interrupt` (either may be null), once set, stop the search at its next node;
  /// `interrupted` in the result tells the second.
  /// With `nearOptimal` (may be null; gap 0 = off), from its time on the search stops at the first
  /// node where the incumbent violates no row and lies within the relative gap of the bound.
  struct NearOptimalStop {
    double gap = 0.0;
    std::chrono::steady_clock::time_point from;
  };
  IntegerProgramResult solveInteger(const std::vector<char>* warmStart, double seconds, const RowSeparator& separate,
                                    bool strongBranching, const std::atomic<bool>* cancel = nullptr,
                                    const std::atomic<bool>* interrupt = nullptr,
                                    const NearOptimalStop* nearOptimal = nullptr) const;
  /// What failed when a check inside Clp or CBC failed in one of the solves (Debian builds COIN-OR
  /// with its assertions on), else "". A CBC search whose check failed with steepest-edge pricing
  /// is made again with Dantzig's (retriedAfterCheck); when that fails too, or a relaxation solve
  /// failed, COIN-OR is not called again for this program: solve returns Failed, solveInteger an
  /// unsolved result with failedCheck, and rows are not added.
  const std::string& failedCheck() const { return failedCheck_; }

 private:
  struct Program;
  std::unique_ptr<Program> program_;
  mutable std::string failedCheck_;
  mutable bool dantzigPricing_ = false;  ///< CBC's primal simplex priced by Dantzig's rule (after a failed check)
};

}  // namespace detail

}  // namespace quadmatch
