// The only file that includes COIN-OR headers: the matching program's linear relaxation (Clp) and
// its integer solve through the CBC driver (CbcMain0/CbcMain1), which adds cuts a bare CbcModel
// lacks, with the conflict rows as a cut generator.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <vector>

#include "CbcModel.hpp"
#include "ClpEventHandler.hpp"
#include "ClpPrimalColumnDantzig.hpp"
#include "CbcCutGenerator.hpp"
#include "CbcEventHandler.hpp"
#include "CbcSolver.hpp"
#include "CglCutGenerator.hpp"
#include "OsiRowCut.hpp"
#include "CoinPackedMatrix.hpp"
#include "CoinPackedVector.hpp"
#include "OsiClpSolverInterface.hpp"
#include "quadmatch/library_checks.h"
#include "quadmatch/matching.h"

namespace quadmatch::detail {
namespace {

int noCallback(CbcModel*, int) { return 0; }

/// The separator as a CGL cut generator: conflict rows found during the search instead of a new
/// CBC run per round of them (Elk 7.5 -> 4.4 s, Armadillo quad 12.9 -> 4.2 s, horse quad 2.6 ->
/// 0.8 s). Its rows hold everywhere, so they are global cuts. Not "must call again": looping every
/// node's LP until no conflict is left cost more than the rounds it saves (Elk, Armadillo quad
/// then ran out of 20 s).
class LazyRows : public CglCutGenerator {
 public:
  LazyRows(const MatchingRelaxation::RowSeparator* separate, int nEdges) : separate_(separate), nEdges_(nEdges) {}
  CglCutGenerator* clone() const override { return new LazyRows(*this); }
  void generateCuts(const OsiSolverInterface& si, OsiCuts& cuts, const CglTreeInfo) override {
    // CBC's small sub-searches run on a reduced copy whose columns are not the edges: nothing to say
    // there (a solution they find still goes through the caller's conflict check).
    if (si.getNumCols() != nEdges_) return;
    for (const auto& row : (*separate_)(si.getColSolution())) {
      const std::vector<double> ones(row.edges.size(), 1.0);
      OsiRowCut cut;
      cut.setRow(int(row.edges.size()), row.edges.data(), ones.data());
      cut.setLb(-COIN_DBL_MAX);
      cut.setUb(row.upper);
      cut.setGloballyValid(true);
      cuts.insert(cut);
    }
  }

 private:
  const MatchingRelaxation::RowSeparator* separate_;
  int nEdges_;
};

/// Some CGL generators print with printf whatever the log level: keep them off our stdout (the CLI
/// prints JSON there). The lock keeps two solves from fighting over the descriptor.
class SilenceStdout {
 public:
  SilenceStdout() : lock_(mutex()) {
    std::fflush(stdout);
    saved_ = dup(STDOUT_FILENO);
    FILE* devnull = std::fopen("/dev/null", "w");
    if (devnull && saved_ >= 0) {
      dup2(fileno(devnull), STDOUT_FILENO);
      std::fclose(devnull);
    }
  }
  ~SilenceStdout() {
    std::fflush(stdout);
    if (saved_ >= 0) {
      dup2(saved_, STDOUT_FILENO);
      close(saved_);
    }
  }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  int saved_ = -1;
};

/// Stops CBC's search at the next node once the caller's cancel flag or its interrupt flag is set
/// (Blender's Cancel, or a start found elsewhere; a search can run for the whole time limit), or,
/// with a near-optimal stop, once its time has come and the incumbent is conflict-free and within
/// its gap of the bound (the bound is kept: CBC's own after a stop is not one).
class StopSearch : public CbcEventHandler {
 public:
  struct Near {
    const MatchingRelaxation::NearOptimalStop* stop = nullptr;
    const MatchingRelaxation::RowSeparator* separate = nullptr;
    bool* stopped = nullptr;
    double* bound = nullptr;
    int columns = 0;  ///< the program's: CBC's sub-searches run on reduced copies with fewer
  };
  StopSearch(const std::atomic<bool>* cancel, const std::atomic<bool>* interrupt, Near near)
      : cancel_(cancel), interrupt_(interrupt), near_(near) {}
  CbcEventHandler* clone() const override { return new StopSearch(*this); }
  CbcAction event(CbcEvent whichEvent) override {
    if (whichEvent != node) return noAction;
    const bool set = (cancel_ && cancel_->load(std::memory_order_relaxed)) ||
                     (interrupt_ && interrupt_->load(std::memory_order_relaxed));
    if (set) return stop;
    return nearEnough() ? stop : noAction;
  }

 private:
  bool nearEnough() const {
    if (!near_.stop || !(near_.stop->gap > 0) || std::chrono::steady_clock::now() < near_.stop->from) return false;
    // Only the search itself: a heuristic's small sub-search (cloned handler) has a reduced copy of
    // the program, whose solution is not over the edges (the separator read past its end) and
    // whose bound is not the program's.
    if (model_->parentModel() || model_->getNumCols() != near_.columns) return false;
    const double* x = model_->bestSolution();
    if (!x) return false;
    const double objective = model_->getObjValue(), bound = model_->getBestPossibleObjValue();
    if (!(objective - bound <= near_.stop->gap * std::max(std::abs(objective), 1e-9))) return false;
    if (!(*near_.separate)(x).empty()) return false;  // an incumbent strong branching took unchecked
    *near_.stopped = true;
    *near_.bound = bound;
    return true;
  }
  const std::atomic<bool>* cancel_;
  const std::atomic<bool>* interrupt_;
  Near near_;
};

/// Stops Clp's simplex at the end of an iteration once the cancel flag (Blender's Cancel) or the
/// interrupt flag is set, or the deadline has passed, and says so in `fired`.
/// - The linear relaxation's solves pass the cancel flag and the matching's deadline (on a flattened
///   cup's dense graph one simplex ran for minutes past a 10 s limit).
/// - CBC's search passes all of them: CBC's own limits act between nodes only, and one re-solve can
///   run for minutes (on Wheel at 60 degrees the one CBC makes before its search,
///   OsiClpSolverInterface::computeLargestAway, took over 20 minutes of a 60 s limit, and Blender's
///   Cancel would have waited as long).
class StopSimplex : public ClpEventHandler {
 public:
  explicit StopSimplex(const std::atomic<bool>* cancel, const std::atomic<bool>* interrupt = nullptr,
                       std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max(),
                       std::atomic<bool>* fired = nullptr)
      : cancel_(cancel), interrupt_(interrupt), deadline_(deadline), fired_(fired) {}
  ClpEventHandler* clone() const override { return new StopSimplex(*this); }
  int event(Event whichEvent) override {
    if (whichEvent != endOfIteration) return -1;
    const bool stop = (cancel_ && cancel_->load(std::memory_order_relaxed)) ||
                      (interrupt_ && interrupt_->load(std::memory_order_relaxed)) ||
                      (deadline_ != std::chrono::steady_clock::time_point::max() &&
                       std::chrono::steady_clock::now() > deadline_);  // (no clock read without a deadline)
    if (!stop) return -1;
    if (fired_) fired_->store(true, std::memory_order_relaxed);
    return 0;
  }

 private:
  const std::atomic<bool>* cancel_;
  const std::atomic<bool>* interrupt_;
  std::chrono::steady_clock::time_point deadline_;
  std::atomic<bool>* fired_;
};

/// The matching program's first rows and bounds: one degree row per port (= 1, or <= 1 for a
/// virtual port), sum x <= |set| - 1 per no-good; fixed and forbidden edges as column bounds.
struct ProgramRows {
  CoinPackedMatrix matrix;
  std::vector<double> rowLower, rowUpper, colLower, colUpper;

  explicit ProgramRows(const MatchingGraph& graph) {
    const int nCols = int(graph.edges.size());
    std::vector<std::vector<int>> portEdges(graph.ports.size());
    for (int e = 0; e < nCols; ++e) {
      portEdges[graph.edges[e].u].push_back(e);
      portEdges[graph.edges[e].v].push_back(e);
    }
    for (size_t p = 0; p < graph.ports.size(); ++p)
      if (!portEdges[p].empty()) add(portEdges[p], graph.ports[p].isVirtual ? 0.0 : 1.0, 1.0);
    for (const auto& set : graph.noGoods)
      if (!set.empty()) add(set, 0.0, double(set.size()) - 1.0);
    // From triplets in one go: appended row by row, the matrix was re-allocated per row (Cheese's
    // 9,384 ports: 1.4 s).
    const std::vector<double> ones(rowIndex.size(), 1.0);
    matrix = CoinPackedMatrix(false, rowIndex.data(), colIndex.data(), ones.data(), CoinBigIndex(rowIndex.size()));
    if (matrix.getNumCols() < nCols) matrix.setDimensions(int(rowLower.size()), nCols);
    colLower.assign(size_t(nCols), 0.0);
    colUpper.assign(size_t(nCols), 1.0);
    for (int e = 0; e < nCols; ++e) {
      if (graph.edges[e].fixed) colLower[e] = 1.0;
      if (graph.edges[e].forbidden) colUpper[e] = 0.0;
    }
  }
  void add(const std::vector<int>& edges, double lower, double upper) {
    for (int e : edges) {
      rowIndex.push_back(int(rowLower.size()));
      colIndex.push_back(e);
    }
    rowLower.push_back(lower);
    rowUpper.push_back(upper);
  }

 private:
  std::vector<int> rowIndex, colIndex;
};

}  // namespace

struct MatchingRelaxation::Program {
  OsiClpSolverInterface solver;
  bool solvedOnce = false;
};

MatchingRelaxation::MatchingRelaxation(const MatchingGraph& graph, const std::vector<double>& weights)
    : program_(std::make_unique<Program>()) {
  ProgramRows rows(graph);
  program_->solver.messageHandler()->setLogLevel(0);
  program_->solver.loadProblem(rows.matrix, rows.colLower.data(), rows.colUpper.data(), weights.data(),
                               rows.rowLower.data(), rows.rowUpper.data());
}

MatchingRelaxation::~MatchingRelaxation() = default;

void MatchingRelaxation::addCliques(const std::vector<std::vector<int>>& cliques) {
  if (!failedCheck_.empty()) return;  // (the program is left as the failed check left it)
  // All rows in one call: one at a time, Clp re-sized its matrix per row (Cheese's first 8,386: 8 s).
  std::vector<CoinPackedVector> rows(cliques.size());
  std::vector<const CoinPackedVectorBase*> pointers(cliques.size());
  for (size_t k = 0; k < cliques.size(); ++k) {
    for (int e : cliques[k]) rows[k].insert(e, 1.0);
    pointers[k] = &rows[k];
  }
  const std::vector<double> lower(cliques.size(), 0.0), upper(cliques.size(), 1.0);
  if (!cliques.empty())
    program_->solver.addRows(int(cliques.size()), pointers.data(), lower.data(), upper.data());
}

void MatchingRelaxation::addRow(const std::vector<int>& edges, double upper) {
  if (!failedCheck_.empty()) return;
  CoinPackedVector row;
  for (int e : edges) row.insert(e, 1.0);
  program_->solver.addRow(row, 0.0, upper);
}

MatchingRelaxation::Status MatchingRelaxation::solve(std::vector<double>& x, double& objective,
                                                     const std::atomic<bool>* cancel,
                                                     std::chrono::steady_clock::time_point deadline) {
  if (!failedCheck_.empty()) return Status::Failed;
  OsiClpSolverInterface& solver = program_->solver;
  const StopSimplex stopOnCancel(cancel, nullptr, deadline);
  solver.getModelPtr()->passInEventHandler(&stopOnCancel);  // copied
  failedCheck_ = callGuardingLibraryChecks([&] {
    if (program_->solvedOnce) solver.resolve();  // dual simplex from the last basis
    else solver.initialSolve();
  });
  if (!failedCheck_.empty()) {
    (void)program_.release();  // left mid-solve: not destroyed either (its event handler is gone with this frame)
    return Status::Failed;
  }
  program_->solvedOnce = true;
  const bool stopped = solver.getModelPtr()->status() == 5;  // by the event handler
  const ClpEventHandler none;
  solver.getModelPtr()->passInEventHandler(&none);
  if (stopped) return Status::Failed;
  if (solver.isProvenPrimalInfeasible()) return Status::Infeasible;
  if (!solver.isProvenOptimal()) return Status::Failed;
  const double* solution = solver.getColSolution();
  x.assign(solution, solution + solver.getNumCols());
  objective = solver.getObjValue();
  return Status::Optimal;
}

namespace {
/// One CBC search of solveInteger on a copy of `relaxation`; pricing its primal simplex with
/// Dantzig's rule or (the default) with steepest edge.
IntegerProgramResult searchOnce(const OsiClpSolverInterface& relaxation, const std::vector<char>* warmStart,
                                double seconds, const MatchingRelaxation::RowSeparator& separate, bool strongBranching,
                                const std::atomic<bool>* cancel, const std::atomic<bool>* interrupt,
                                const MatchingRelaxation::NearOptimalStop* nearOptimal, bool dantzigPricing) {
  IntegerProgramResult result;
  OsiClpSolverInterface solver(relaxation);
  const int nCols = solver.getNumCols();
  for (int e = 0; e < nCols; ++e) solver.setInteger(e);

  // On the heap: a search left by a failed check is not destroyed (its state is whatever the check
  // found), only leaked.
  auto searched = std::make_unique<CbcModel>(solver);
  CbcModel& model = *searched;
  model.setUseElapsedTime(true);
  LazyRows lazyRows(&separate, nCols);
  model.addCutGenerator(&lazyRows, 1, "conflicts", true, true);
  model.cutGenerator(model.numberCutGenerators() - 1)->setGlobalCuts(true);
  bool stoppedNearOptimal = false;
  double boundAtStop = 0.0;
  if (cancel || interrupt || nearOptimal) {
    const StopSearch stopSearch(cancel, interrupt, {nearOptimal, &separate, &stoppedNearOptimal, &boundAtStop, nCols});
    model.passInEventHandler(&stopSearch);  // copied (the flags it sets are the caller's)
  }
  // CBC's -sec acts at nodes; the simplex gets a little more before it is stopped from inside.
  std::atomic<bool> lpStopped{false};
  const auto lpDeadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(std::max(0.05, seconds) * 1.1 + 1.0));
  const StopSimplex stopSimplex(cancel, interrupt, lpDeadline, &lpStopped);
  if (auto* clp = dynamic_cast<OsiClpSolverInterface*>(model.solver())) {
    clp->getModelPtr()->passInEventHandler(&stopSimplex);  // copied, and copied with the solver
    if (dantzigPricing) {
      ClpPrimalColumnDantzig dantzig;
      clp->getModelPtr()->setPrimalColumnPivotAlgorithm(dantzig);  // copied too
    }
  }
  CbcSolverUsefulData data;
  data.noPrinting_ = true;
  CbcMain0(model, data);
  model.setLogLevel(0);
  if (warmStart) {
    std::vector<std::pair<std::string, double>> start;
    start.reserve(size_t(nCols));
    for (int e = 0; e < nCols; ++e) start.emplace_back(model.solver()->getColName(e), (*warmStart)[e] ? 1.0 : 0.0);
    model.setMIPStart(start);
  }
  const std::string secondsArg = std::to_string(std::max(0.05, seconds));
  // Primal heuristics off: the MIP start (a repaired blossom matching) already gives an incumbent, and
  // CBC's heuristics took most of the time on these programs (Fertility 1.8 -> 0.8 s, Kitten 5.0 ->
  // 1.1 s, Armadillo quad 16 -> 7 s, same optima). No preprocessing, and of the cuts only clique and
  // Gomory cuts: the rest (probing most) cost more than they cut off on these set-partitioning
  // programs (whole matching solve, same optima: Fertility 0.50 -> 0.13 s, Kitten 0.88 -> 0.22 s,
  // Botijo-QC quad 1.7 -> 0.44 s, Armadillo quad 17 -> 12 s, Elk 9 -> 6.8 s; with every cut off Elk
  // takes twice as long).
  const char* argv[] = {"quadmatch", "-log",  "0",      "-sec",  secondsArg.c_str(), "-heuristics", "off",
                        "-preprocess", "off", "-cuts", "off",   "-clique",           "on",          "-gomory",
                        "on",        "-strong", strongBranching ? "5" : "0", "-solve", "-quit"};
  {
    SilenceStdout quiet;  // (restored after a failed check too: it lives outside the guarded call)
    result.failedCheck = callGuardingLibraryChecks(
        [&] { CbcMain1(int(sizeof(argv) / sizeof(argv[0])), argv, model, noCallback, data); });
  }
  if (!result.failedCheck.empty()) {
    (void)searched.release();
    return result;
  }

  // A search whose simplex was stopped has pruned nodes it never solved: nothing it proved holds.
  result.lpStopped = lpStopped.load();
  result.provenOptimal = model.isProvenOptimal() && !result.lpStopped;
  result.provenInfeasible = model.isProvenInfeasible() && !result.lpStopped;
  result.timeLimitReached = model.maximumSecondsReached() || result.lpStopped;
  result.bound = model.getBestPossibleObjValue();
  result.interrupted = interrupt && interrupt->load() && !result.provenOptimal && !result.provenInfeasible;
  if (result.lpStopped) result.bound = -COIN_DBL_MAX;  // its nodes' bounds may not hold either
  if (stoppedNearOptimal && !result.provenOptimal && !result.interrupted && !result.lpStopped) {
    result.nearOptimal = true;
    result.bound = boundAtStop;
  }
  if (const double* x = model.bestSolution()) {
    result.solved = true;
    result.x.resize(size_t(nCols));
    for (int e = 0; e < nCols; ++e) result.x[e] = x[e] > 0.5;
    result.objective = model.getObjValue();
  }
  return result;
}

}  // namespace

IntegerProgramResult MatchingRelaxation::solveInteger(const std::vector<char>* warmStart, double seconds,
                                                      const RowSeparator& separate, bool strongBranching,
                                                      const std::atomic<bool>* cancel,
                                                      const std::atomic<bool>* interrupt,
                                                      const NearOptimalStop* nearOptimal) const {
  if (!failedCheck_.empty()) {
    IntegerProgramResult result;
    result.failedCheck = failedCheck_;
    return result;
  }
  const auto begin = std::chrono::steady_clock::now();
  IntegerProgramResult result = searchOnce(program_->solver, warmStart, seconds, separate, strongBranching, cancel,
                                           interrupt, nearOptimal, dantzigPricing_);
  // Steepest-edge pricing is the faster, but Debian's Clp checks (an assertion) that the column it
  // chose has a reduced cost of the right sign, and on Elk with a needle at 20 degrees one did not
  // (ClpPrimalColumnSteepest.cpp:729, in a primal re-solve of strong branching; 5 of 5 runs). The
  // search is then made again, with this and later rounds priced by Dantzig's rule, which chooses
  // by that sign itself. Dantzig's in every search cost time where strong branching re-solves much
  // (Sharp sphere's matching at 45 degrees 3.1 -> 15.8 s, Dragon's 0.52 -> 0.62 s; same optima).
  if (!result.failedCheck.empty() && !dantzigPricing_) {
    dantzigPricing_ = true;
    const std::string failed = result.failedCheck;
    const double spent = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    result = searchOnce(program_->solver, warmStart, std::max(0.05, seconds - spent), separate, strongBranching,
                        cancel, interrupt, nearOptimal, true);
    result.retriedAfterCheck = failed;
  }
  if (!result.failedCheck.empty()) failedCheck_ = result.failedCheck;
  return result;
}

}  // namespace quadmatch::detail
