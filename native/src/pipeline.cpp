#include "quadmatch/pipeline.h"

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <functional>
#include <set>
#include <cmath>
#include <tuple>
#include <nlohmann/json.hpp>

#include "quadmatch/errors.h"
#include "quadmatch/given_parameterization.h"
#include "quadmatch/two_threads.h"
#include "quadmatch/matching.h"
#include "quadmatch/refinement.h"

namespace quadmatch {

namespace {
constexpr Stage kStages[] = {Stage::Read, Stage::Field, Stage::Parameterization,
                             Stage::Graph, Stage::Matching, Stage::Layout};

class Stopwatch {
 public:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

void requirePositive(double value, const char* name) {
  if (!(value > 0) || !std::isfinite(value))
    throw InputError(std::string("option ") + name + " must be a positive number, got " + numberText(value));
}

/// The straight separatrix of every triangle candidate, traced once: one whose line meets a
/// singularity or the boundary is forbidden. The traces are independent, so they are done in small
/// chunks by whichever thread calls run() (both cores, or the one the first matching solve leaves).
class CandidateCheck {
 public:
  CandidateCheck(const SurfaceMesh& surface, const LayoutResult& result) : surface_(surface), result_(result) {
    for (size_t e = 0; e < result.graph->graph.edges.size(); ++e)
      if (result.graph->origins[e].kind == EdgeOrigin::Triangle) edges_.push_back(int(e));
    chunks_.resize((edges_.size() + kChunk - 1) / kChunk);
  }
  /// Traces chunks until none is left; any number of threads may call it at once.
  void run() {
    for (size_t c = next_++; c < chunks_.size(); c = next_++) {
      const auto first = edges_.begin() + long(c * kChunk);
      const std::vector<int> edges(first, first + long(std::min(kChunk, edges_.size() - c * kChunk)));
      chunks_[c] = traceChosenSeparatrices(surface_.mesh, *result_.parameterization, *result_.ports, *result_.graph,
                                           edges, /*keepCurves=*/false);
      finished_ = clock_.seconds();
    }
  }
  /// After every run() returned: forbids the untraceable candidates in the stored graph and records
  /// them, with the time the check took (start to its last chunk).
  void apply(LayoutResult& result) const {
    result.untraceableEdges.clear();
    result.untraceableBecause.clear();
    for (const auto& chunk : chunks_) {
      result.untraceableEdges.insert(result.untraceableEdges.end(), chunk.rejected.begin(), chunk.rejected.end());
      for (const auto& [why, count] : chunk.rejectedBecause) result.untraceableBecause[why] += count;
    }
    for (int e : result.untraceableEdges) result.graph->graph.edges[e].forbidden = true;
    result.untraceableCandidates = result.untraceableEdges.size();
    result.timings.emplace_back("separatrix_check", finished_.load());
  }

 private:
  static constexpr size_t kChunk = 32;
  const SurfaceMesh& surface_;
  const LayoutResult& result_;
  std::vector<int> edges_;
  std::vector<SeparatrixGeometry> chunks_;
  std::atomic<size_t> next_{0};
  std::atomic<double> finished_{0.0};
  Stopwatch clock_;
};

/// Where the field's indices do not sum to 4 x the Euler characteristic, the boundary does not
/// run along the field (only a given field or parameterization can do that): "; ..." saying so, else "".
/// Patches at such a rim cannot be quads, and where it has no corners no separatrix may start at all.
std::string rimAcrossTheField(const SurfaceMesh& surface, const LayoutResult& result) {
  const long euler = surface.info.eulerCharacteristic;  // (the intake's; splitting edges keeps it)
  if (!result.field || result.field->indexSum4 == 4 * euler) return "";
  return "; the field's indices sum to " + std::to_string(result.field->indexSum4) + "/4, not the " +
         std::to_string(4 * euler) + "/4 (4 x the Euler characteristic " + std::to_string(euler) +
         ") of a field along the boundary" +
         (result.parameterization && result.parameterization->given
              ? ": the given parameterization's boundary does not follow its isolines; give one whose boundary "
                "runs along u or v, or compute one (clear the given UV map)"
              : "");
}

void solveLayoutWith(const SurfaceMesh& surface, const LayoutOptions& options, const Context& context,
                     LayoutResult& result, CandidateCheck* pendingCheck, const Stopwatch& stageClock);
void runLayoutOnce(const SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options,
                   const Context& context, LayoutResult& result);
void runLayoutWithRemedies(const SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options,
                           const Context& context, LayoutResult& result);
void runLayoutUnfolding(const SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options,
                        const Context& context, LayoutResult& result);
void buildGraphAndSolve(const SurfaceMesh& surface, const LayoutOptions& options, const GraphOptions& graphOptions,
                        const Context& context, LayoutResult& result);
/// Seconds spent in the matching so far (at most: a discarded attempt counts whole).
double matchingSecondsOf(const LayoutResult& result);
/// When `result`'s first matching proved its graph has no conflict-free perfect matching: the graph
/// grown without the spiral stop, solved in the matching time left, and kept if its layout is better.
void liftSpiralStop(const SurfaceMesh& surface, const LayoutOptions& options, double matchingSpentElsewhere,
                    double maxSeconds, const Context& context, LayoutResult& result);
void lengthenIsolines(const SurfaceMesh& surface, const LayoutOptions& options, double matchingSpentElsewhere,
                      const Context& context, LayoutResult& result);
/// Pure quad input: its quad structure into `result` when the quads are to be followed, i.e. when at
/// most options.maxIrregularFraction of its vertices are irregular; otherwise why not (a remesher's
/// quads, whose base complex is about a patch per quad, are laid out by the cross field instead).
/// A model with at most 100 irregular vertices keeps its quads whatever their share: a low-poly
/// model's vertices are mostly its corners (the cube's 8 of 8, a 2 x 2 grid's 4 of 9).
bool quadsAreALayout(const SurfaceMesh& surface, const LayoutOptions& options, LayoutResult& result) {
  QuadStructure quads = analyzeQuadStructure(surface);
  result.quadIrregularVertices = quads.irregularVertices.size();
  const double fraction = double(quads.irregularVertices.size()) / double(std::max<size_t>(1, surface.mesh.n_vertices()));
  if (fraction > options.maxIrregularFraction && quads.irregularVertices.size() > 100) {
    char text[320];
    std::snprintf(text, sizeof text,
                  "%.0f %% of its vertices are irregular (%zu of %zu; base complex %zu patches for %zu quads), "
                  "more than %.0f %%: a remesher's quads, laid out by a cross field instead",
                  100.0 * fraction, quads.irregularVertices.size(), size_t(surface.mesh.n_vertices()),
                  quads.baseComplexPatches, surface.quads.size(), 100.0 * options.maxIrregularFraction);
    result.quadsNotFollowedBecause = text;
    return false;
  }
  result.quadStructure = std::move(quads);
  return true;
}
/// The graph's options: spiral stop ratio (0: none) and Lmax in diagonals of this surface.
GraphOptions graphOptionsFor(const SurfaceMesh& surface, double rho, double lmaxFactor) {
  GraphOptions graph;
  graph.rho = rho;
  graph.lmaxFactor = lmaxFactor;
  graph.diagonal = surface.info.bboxDiagonal;
  return graph;
}
bool partOfLayoutStage(const std::string& name) {
  return name == "graph" || name == "conflicts" || name == "separatrix_check" || name == "matching" ||
         name == "layout";
}
/// Wall seconds of the timings from `first` on: the layout stage's parts overlap (the candidate
/// check runs beside the first matching solve), so where the stage's own clock is given it counts
/// instead of them.
double runSeconds(const Timings& timings, size_t first = 0) {
  const bool stageClocked = std::any_of(timings.begin() + long(first), timings.end(),
                                        [](const auto& t) { return t.first == "layout_stage"; });
  double total = 0.0;
  for (size_t k = first; k < timings.size(); ++k) {
    const auto& [name, seconds] = timings[k];
    if (stageClocked ? !partOfLayoutStage(name) : name != "layout_stage") total += seconds;
  }
  return total;
}
bool validLayout(const LayoutResult& r) { return r.patches && r.patches->valid; }
/// Which of two runs' layouts is better: valid first, then fewer bad patches (no layout is worst).
std::pair<int, size_t> layoutBadness(const LayoutResult& r) {
  if (!r.patches) return std::make_pair(2, size_t(0));
  return std::make_pair(r.patches->valid ? 0 : 1, r.patches->nonQuadPatches + r.patches->nonDiskPatches);
}
/// The same, then the lower matching objective (the paper's energy: total separatrix length, in
/// the same parametric unit for both fields), for two runs with different fields.
std::tuple<int, size_t, double> layoutRank(const LayoutResult& r) {
  const auto [invalid, bad] = layoutBadness(r);
  return {invalid, bad, r.matching ? r.matching->objective : 0.0};
}
}  // namespace

Timings timingsCarriedToRegrownGraph(const Timings& timings) {
  const auto graphEntry =
      std::find_if(timings.begin(), timings.end(), [](const auto& t) { return t.first == "graph"; });
  Timings carried(timings.begin(), graphEntry);
  // After the first graph's own entries, every remedy's stays (discarded runs' seconds: flips
  // unfolded, the other guidance, creases let go, earlier regrown graphs). Only the three regrown
  // graphs' names were kept once, and a kept regrown graph lost the unfolded run's seconds: Sharp
  // sphere at 30 degrees reported 54 s of a 70 s run.
  for (auto t = graphEntry; t != timings.end(); ++t)
    if (!partOfLayoutStage(t->first) && t->first != "layout_stage") carried.push_back(*t);
  return carried;
}

const char* stageName(Stage stage) {
  switch (stage) {
    case Stage::Read: return "read";
    case Stage::Field: return "field";
    case Stage::Parameterization: return "parameterization";
    case Stage::Graph: return "graph";
    case Stage::Matching: return "matching";
    default: return "layout";
  }
}

Stage parseStage(const std::string& name) {
  for (Stage s : kStages)
    if (name == stageName(s)) return s;
  throw InputError("unknown stage '" + name + "': use read, field, parameterization, graph, matching or layout");
}

FieldGuidance parseFieldGuidance(const std::string& name) {
  if (name == "auto") return FieldGuidance::Auto;
  if (name == "surface") return FieldGuidance::Surface;
  if (name == "smoothed") return FieldGuidance::SmoothedCopy;
  throw InputError("unknown field guidance '" + name + "': use auto, surface or smoothed");
}

void LayoutOptions::validate() const {
  if (!(alpha >= 0) || !(alpha <= MatchingOptions::kMaxAlpha))
    throw InputError("option alpha must be in [0, 1e6], got " + numberText(alpha));
  if (!(rho > 1) || !std::isfinite(rho)) throw InputError("option rho must be a number > 1, got " + numberText(rho));
  requirePositive(sizing, "sizing");
  if (sizing > 1) throw InputError("option sizing is relative to the bounding diagonal and must be <= 1");
  if (sizing < 1e-6)  // (at 1e-15 the separatrices' lengths overflowed the integer grid)
    throw InputError("option sizing must be at least 1e-6 of the bounding diagonal, got " + numberText(sizing));
  requirePositive(lmaxFactor, "lmax-factor");
  requirePositive(timeLimit, "time-limit");
  if (!(mipGap >= 0) || mipGap >= 1) throw InputError("option mip-gap is a relative gap and must be in [0, 1)");
  if (!(maxIrregularFraction >= 0) || maxIrregularFraction > 1)
    throw InputError("option max-irregular is a fraction of the vertices and must be in [0, 1]");
  if (!(features.sharpAngleDeg >= 0) || features.sharpAngleDeg >= 180)
    throw InputError("option sharp-angle must be in [0, 180) degrees (0 = off)");
  // (NaN here gave a field of NaNs and a layout of 23 patches on a torus that has none.)
  if (!(field.curvatureAlignment >= 0) || !std::isfinite(field.curvatureAlignment))
    throw InputError("option curvature-alignment must be a number >= 0");
  if (!(field.smoothedAlignment >= 0) || !std::isfinite(field.smoothedAlignment))
    throw InputError("option smoothed-alignment must be >= 0");
  if (!(field.dipoleRadius >= 0) || field.dipoleRadius > 1)
    throw InputError("option dipole-radius is a fraction of the bounding diagonal and must be in [0, 1]");
  if (!(field.smoothingScale >= 0) || field.smoothingScale > 1)
    throw InputError("option field-smoothing is a fraction of the bounding diagonal and must be in [0, 1]");
  if (!(field.spikeDefectDegrees > 0) || field.spikeDefectDegrees >= 180)
    throw InputError("option spike-defect is an angle defect in degrees and must be in (0, 180)");
  if (field.guidance == FieldGuidance::SmoothedCopy && field.smoothingScale == 0)
    throw InputError("field guidance 'smoothed' needs a field smoothing above 0");
}

void prepareSurface(SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options) {
  if (options.splitFeatureEdges && options.givenUV.empty()) {
    splitEdgesBetweenFeatures(surface, sharpEdges, options.features);
    splitRegionsShortOfVertices(surface, sharpEdges, options.features);
  }
}

namespace {
void runLayoutWithPairsKept(const SurfaceMesh& surface, const std::vector<int>& sharpEdges,
                            const LayoutOptions& options, const Context& context, LayoutResult& result);
void runLayoutWithCreasesLetGo(const SurfaceMesh& surface, const std::vector<int>& sharpEdges,
                               const LayoutOptions& options, const Context& context, LayoutResult& result);

/// Another whole run (`run` fills a result that starts with the caller's first `givenTimings`
/// timings), kept in `result` when its layout ranks better; the discarded run's seconds go to the
/// timing `timing`. Returns whether the new run was kept. (What `run` throws passes through, with
/// `result` as it was.)
bool keepTheBetterRun(size_t givenTimings, const char* timing, LayoutResult& result,
                      const std::function<void(LayoutResult&)>& run) {
  LayoutResult other;
  other.timings.assign(result.timings.begin(), result.timings.begin() + long(givenTimings));
  run(other);
  const bool keep = layoutRank(other) < layoutRank(result);
  if (keep) std::swap(result, other);  // `other` is now the run discarded
  result.timings.emplace_back(timing, runSeconds(other.timings, givenTimings));
  return keep;
}

/// The remedies of the run that starts now may start for the window runLayout set (none set: no bound).
void openRemedyWindow(const Context& context) {
  if (RemedyDeadline* deadline = context.remedyDeadline.get())
    deadline->until = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                             std::chrono::duration<double>(deadline->windowSeconds));
}

/// Whether the remedy `what` may start: within its run's remedy window. If not, it is recorded
/// (once) as not started.
bool remedyMayStart(const Context& context, const std::string& what) {
  RemedyDeadline* deadline = context.remedyDeadline.get();
  if (!deadline || std::chrono::steady_clock::now() < deadline->until) return true;
  if (std::find(deadline->notStarted.begin(), deadline->notStarted.end(), what) == deadline->notStarted.end())
    deadline->notStarted.push_back(what);
  return false;
}
}  // namespace

void runLayout(const SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options,
               const Context& context, LayoutResult& result) {
  options.validate();
  // The remedies start only within kRemedyStartLimits time limits of their run's start (capped: a
  // limit of 1e300 s).
  const double remedyWindow = std::min(1e9, LayoutOptions::kRemedyStartLimits * options.timeLimit);
  Context bounded = context;
  bounded.remedyDeadline = std::make_shared<RemedyDeadline>();
  bounded.remedyDeadline->windowSeconds = remedyWindow;
  runLayoutWithCreasesLetGo(surface, sharpEdges, options, bounded, result);
  result.remediesNotStarted = bounded.remedyDeadline->notStarted;
  result.remedyStartDeadlineS = remedyWindow;
  if (!result.remediesNotStarted.empty() && !validLayout(result)) {
    std::string names;
    for (const std::string& name : result.remediesNotStarted) names += (names.empty() ? "" : ", ") + name;
    const std::string notTried = "; not tried for want of time: " + names + " (a remedy starts only within " +
                                 numberText(LayoutOptions::kRemedyStartLimits) + " x the time limit, " +
                                 numberText(remedyWindow) + " s, of its run's start: raise the time limit, CLI "
                                 "--time-limit)";
    if (!result.failure.empty())
      result.failure += notTried;
    else if (result.patches)
      result.invalidBecause += notTried;
  }
  // The remedies' runs solve with what is left of the time limit, and the kept run's solves are
  // filed under those limits. They are filed again under the caller's, so that an alpha re-solve
  // with it (the add-on's redo panel going back to this alpha) finds them: before, it found them
  // only when the first run was kept, which on a busy machine it sometimes was not.
  std::map<std::pair<double, double>, SolvedLayout> refiled;
  for (auto& [key, solved] : result.solvedByAlpha) {
    const auto callersKey = std::make_pair(key.first, options.timeLimit);
    const auto filed = refiled.find(callersKey);
    if (filed == refiled.end() || filed->second.sequence < solved.sequence) refiled[callersKey] = std::move(solved);
  }
  result.solvedByAlpha = std::move(refiled);
}

namespace {
void runLayoutWithCreasesLetGo(const SurfaceMesh& surface, const std::vector<int>& sharpEdges,
                               const LayoutOptions& options, const Context& context, LayoutResult& result) {
  const size_t givenTimings = result.timings.size();  // the caller's (e.g. "read")
  openRemedyWindow(context);
  runLayoutWithPairsKept(surface, sharpEdges, options, context, result);
  // 5. Still not valid, and singularities have the wrong number of ports at vertices of creases the
  //    sharp angle marked: the parameterization cannot follow those creases there (Chassis at 45
  //    degrees: six notches 2 x 4 units, whose 24 corners fold). Those vertices' creases by angle are
  //    let go (the user's sharp edges stay), or when they have none their neighbours' (ABC 8 at 45:
  //    its folded singularities lie one edge off the creases), up to twice; the better layout is
  //    kept, and says so.
  if (options.stopAfter != Stage::Layout || options.features.sharpAngleDeg <= 0) return;
  const std::set<int> userSharp(sharpEdges.begin(), sharpEdges.end());
  LayoutOptions letGo = options;
  for (int round = 0; round < 2 && !validLayout(result); ++round) {
    if (!result.ports || !result.features) return;
    const size_t before = letGo.features.letGo.size();
    auto letGoAt = [&](OpenMesh::VertexHandle v) {
      for (auto e : surface.mesh.ve_range(v))
        if (result.features->isSharpEdge[e.idx()] && !userSharp.count(e.idx())) letGo.features.letGo.push_back(e.idx());
    };
    for (int v : result.ports->mismatchedVertices) letGoAt(OpenMesh::VertexHandle(v));
    if (letGo.features.letGo.size() == before)  // none at them: their neighbours' (ABC 8 at 45 degrees)
      for (int v : result.ports->mismatchedVertices)
        for (auto w : surface.mesh.vv_range(OpenMesh::VertexHandle(v))) letGoAt(w);
    if (letGo.features.letGo.size() == before) return;
    // (Not bounded by the window: a cure for what the run diagnosed, at most twice. Bunny at 20 degrees
    // and Wheel at 60 were valid only with them, after the other remedies, which the window now cuts.)
    openRemedyWindow(context);
    Stopwatch retryClock;
    bool keepRetry = false;
    try {
      keepRetry = keepTheBetterRun(givenTimings, "creases_let_go", result, [&](LayoutResult& retry) {
        runLayoutWithPairsKept(surface, sharpEdges, letGo, context.forAttempt("creases let go"), retry);
      });
    } catch (const CancelledError&) {
      throw;
    } catch (const std::exception&) {  // e.g. a solver error: the layout with the creases stands
      result.creasesLetGoTried = true;
      result.timings.emplace_back("creases_let_go", retryClock.seconds());
      return;
    }
    result.creasesLetGoTried = true;
    result.creasesLetGoKept = result.creasesLetGoKept || keepRetry;
    if (!keepRetry) return;
  }
}

void runLayoutWithPairsKept(const SurfaceMesh& surface, const std::vector<int>& sharpEdges,
                            const LayoutOptions& options, const Context& context, LayoutResult& result) {
  const size_t givenTimings = result.timings.size();  // the caller's (e.g. "read")
  runLayoutWithRemedies(surface, sharpEdges, options, context, result);
  if (options.stopAfter != Stage::Layout || validLayout(result) || !result.field ||
      result.field->cancelledDipoles + result.field->smoothedCopyCancelledDipoles == 0)
    return;  // (no pair cancelled: the run with them kept would be the same)
  if (!remedyMayStart(context, "singularity pairs kept")) return;
  // 4. Singularity pairs cancelled (an option) and still not valid: the field that turns inside a
  //    former pair can leave patches no re-solve makes quads (Bob at 0.2, Dragon at 0.2). The run with
  //    the pairs kept is tried, and the better layout kept.
  LayoutOptions pairsKept = options;
  pairsKept.field.dipoleRadius = 0;
  const bool keepPlain = keepTheBetterRun(givenTimings, "pairs_kept", result, [&](LayoutResult& plain) {
    runLayoutWithRemedies(surface, sharpEdges, pairsKept, context.forAttempt("singularity pairs kept"), plain);
  });
  result.uncancelledTried = true;
  result.uncancelledKept = keepPlain;
}

void runLayoutWithRemedies(const SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options,
                           const Context& context, LayoutResult& result) {
  const size_t givenTimings = result.timings.size();  // the caller's (e.g. "read")
  runLayoutUnfolding(surface, sharpEdges, options, context, result);
  if (options.stopAfter != Stage::Layout || validLayout(result)) return;
  // Not valid. Two remedies, in this order (the first changes less):
  // 1. The field's guidance (the surface's curvature or its smoothed copy's field) was chosen by how
  //    far the two disagree; neither choice gives a valid layout on every mesh. The other guidance
  //    gets a try: over the 71 readable shared meshes 57 valid layouts with the first choice, 64
  //    with both.
  // 2. Where a graph has no conflict-free perfect matching, it is grown without the spiral stop
  //    (liftSpiralStop): the first guidance's graph first, then, if neither layout is valid, the
  //    other's (ABC 3, Sword). Trying it instead of the other guidance gave valid layouts that were
  //    far worse (Hand 362 patches against 115 with the other guidance).
  // The better layout is kept (valid first, then fewer bad patches, then the lower matching
  // objective); all runs share the matching's time limit (each gets at least a tenth of it). An
  // alpha re-solve (solveLayout) then works on the kept run's graph.
  std::optional<LayoutResult> second;  // the other guidance's run
  std::string secondError;
  double failedSecondSeconds = 0;
  if (options.field.guidance == FieldGuidance::Auto && result.field && result.field->curvatureDisagreementDeg >= 0 &&
      remedyMayStart(context, "other field guidance")) {
    LayoutOptions other = options;
    other.field.guidance = result.field->followsSmoothedCopy ? FieldGuidance::Surface : FieldGuidance::SmoothedCopy;
    other.timeLimit = std::max(0.1 * options.timeLimit, options.timeLimit - matchingSecondsOf(result));
    const Context retryContext = context.forAttempt("other field guidance");  // the progress names the second pass
    second.emplace();
    second->timings.assign(result.timings.begin(), result.timings.begin() + long(givenTimings));
    Stopwatch secondClock;
    try {
      runLayoutUnfolding(surface, sharpEdges, other, retryContext, *second);
    } catch (const CancelledError&) {
      throw;
    } catch (const std::exception& e) {
      secondError = e.what();  // e.g. a solver error: the first layout stands, reported
      failedSecondSeconds = secondClock.seconds();
      second.reset();
    }
  }
  // (Also when the other guidance's layout is valid: the first guidance's grown graph may give a
  // shorter one, Elk 356 -> 273 patches; then in a quarter of the time limit at most.)
  const double liftSeconds = second && validLayout(*second) ? 0.25 * options.timeLimit : options.timeLimit;
  liftSpiralStop(surface, options, second ? matchingSecondsOf(*second) : 0.0, liftSeconds, context, result);
  // The other guidance's graph is grown too when the first's grown one is valid, if the other's
  // layout, invalid with its conflicts relaxed, has fewer patches: it may give the shorter valid one
  // (Hand closed with its vertices in another order: 352 patches from the first guidance, the
  // other's relaxed 126, grown 190; in the file's order the other's graph has a conflict-free
  // matching with the spiral stop, 115). Not otherwise: on Sword (183 against 231) it took 4 s
  // for nothing. Then in a quarter of the time limit at most.
  const auto patchesOf = [](const LayoutResult& r) { return r.patches ? r.patches->patches : size_t(0); };
  if (second && !validLayout(*second) &&
      (!validLayout(result) || (second->patches && patchesOf(*second) < patchesOf(result))))
    liftSpiralStop(surface, options, matchingSecondsOf(result),
                   validLayout(result) ? 0.25 * options.timeLimit : options.timeLimit, context, *second);
  // 3. Neither valid and still provably no conflict-free matching: the first guidance's isolines to
  //    twice Lmax.
  if (!validLayout(result) && (!second || !validLayout(*second)))
    lengthenIsolines(surface, options, second ? matchingSecondsOf(*second) : 0.0, context, result);
  const bool keepSecond = second && layoutRank(*second) < layoutRank(result);
  if (keepSecond) {
    const double disagreement = result.field->curvatureDisagreementDeg;
    std::swap(result, *second);
    if (result.field->curvatureDisagreementDeg < 0) result.field->curvatureDisagreementDeg = disagreement;
  }
  if (second || !secondError.empty()) {
    result.otherGuidanceTried = true;
    result.otherGuidanceKept = keepSecond;
    result.otherGuidanceError = secondError;
    // The discarded run's time (its field, parameterization, graphs and matchings) stays counted.
    result.timings.emplace_back("other_guidance",
                                second ? runSeconds(second->timings, givenTimings) : failedSecondSeconds);
  }
}

// One run; when its layout is not valid and its map has flipped triangles outside the singularities'
// 1-rings (where the parameterization's repairs stop), again with those unfolded too
// (unfoldAnywhere), in the matching time left; the better is kept. Fandisk 7k at 45 degrees in 14
// other vertex orders: 5 valid layouts before, 12 with it (30-57 flipped triangles beside its
// valence-5 singularities, or rings a turn short that unfolding leaves to the winding repair); Part
// in another order: a strip whose two sides crossed. Not on valid layouts: there it changed Block at
// 45 degrees (7 flipped triangles, valid) into a graph without a conflict-free matching. Not where
// the matching itself failed (conflicts relaxed, ports left open, no layout): the flips did not make
// those patches, and the other remedies are for it. On the CAD parts at 30, 45 and 60 degrees such
// unfolded runs made one layout valid in 84 runs (Anchor at 60: 189 patches, 223 without) and cost
// 137 of 528 s (Chassis at 30 degrees: 37 -> 22 s, four unfolded runs of 4 s).
void runLayoutUnfolding(const SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options,
                        const Context& context, LayoutResult& result) {
  const size_t givenTimings = result.timings.size();  // the caller's (e.g. "read")
  runLayoutOnce(surface, sharpEdges, options, context, result);
  // (Not where singularity pairs were cancelled: the run with them kept comes first, and it gets this
  // too. Bob at a dipole radius of 0.2 unfolded: 5 patches, RSD 49 %; with the pairs kept, 38.)
  if (options.stopAfter != Stage::Layout || options.unfoldAnywhere || !options.givenUV.empty() ||
      !result.patches || validLayout(result) || !result.parameterization ||
      result.parameterization->flippedTriangles == 0 || result.conflictsRelaxed || !result.portsLeftOpen.empty() ||
      (result.field && result.field->cancelledDipoles + result.field->smoothedCopyCancelledDipoles > 0) ||
      !remedyMayStart(context, "flips unfolded"))
    return;
  LayoutOptions unfold = options;
  unfold.unfoldAnywhere = true;
  unfold.timeLimit = std::max(0.1 * options.timeLimit, options.timeLimit - matchingSecondsOf(result));
  const bool kept = keepTheBetterRun(givenTimings, "unfolded_flips", result, [&](LayoutResult& retry) {
    runLayoutOnce(surface, sharpEdges, unfold, context.forAttempt("flips unfolded"), retry);
  });
  result.unfoldTried = true;
  result.unfoldKept = kept;
}

/// The add-on's other constraints, for the advice where constraint edges meet at odd angles.
const std::string kFewerConstraintsInBlender = "; in Blender also fewer seams, material or face-set boundaries as "
                                               "constraints";

/// Where a parameterization whose system could not be solved likely failed, for a bad-input message
/// (" where ...; what to do"), or "" when none of the known causes holds (an internal error): a crack
/// of zero width or a mesh far from the origin (the intake's warnings), constraint edges at odd
/// angles, or triangles all but collapsed.
std::string whyTheParameterizationFailed(const SurfaceMesh& surface, const LayoutResult& result) {
  std::string where;
  if (!surface.info.zeroWidthCrack.empty())
    where = " where the surface is cracked: " + surface.info.zeroWidthCrack +
            "; merge the crack's vertices (Blender: Mesh > Clean Up > Merge by Distance)";
  else if (!surface.info.farFromOrigin.empty())
    where = ": " + surface.info.farFromOrigin +
            "; move the mesh near the origin (Blender: Object > Set Origin > Origin to Geometry, then clear "
            "the location)";
  // Constraint edges at odd angles to each other (a poked grid with every face's own material:
  // 212 of 324 edges constraints, 65 faces with two of them at 45 degrees) leave ties the
  // combing cannot resolve consistently.
  else if (result.field->conflictingConstraintFaces > 0)
    where = " where the constraint edges meet at angles no cross field can follow: " +
            std::to_string(result.field->conflictingConstraintFaces) +
            " faces have two constraint edges neither parallel nor at right angles; mark fewer edges sharp (a "
            "larger sharp angle" + kFewerConstraintsInBlender + ")";
  // Triangles all but collapsed (a sphere thinned to 1e-4 with a region squeezed to a point: areas
  // 6e-11 of the largest; their energy's weights, about 1e10, left the system indefinite).
  if (where.empty()) {
    const TriMesh& mesh = surface.mesh;
    double thinnest = 1.0;
    OpenMesh::FaceHandle face;
    for (auto f : mesh.faces()) {
      double longestSquared = 0;
      for (auto h : mesh.fh_range(f)) longestSquared = std::max(longestSquared, double(mesh.calc_edge_sqr_length(h)));
      const double ratio = longestSquared > 0 ? 2 * mesh.calc_face_area(f) / longestSquared : 0.0;  // height / longest side
      if (ratio < thinnest) thinnest = ratio, face = f;
    }
    if (face.is_valid() && thinnest < 1e-6) {
      std::string corners;
      for (auto v : mesh.fv_range(face)) {
        const int input = size_t(v.idx()) < surface.vertexToInput.size() ? surface.vertexToInput[v.idx()] : -1;
        corners += (corners.empty() ? "" : ", ") + (input >= 0 ? std::to_string(input) : std::string("a new one"));
      }
      where = " at triangles too thin for it: the thinnest, of face " +
              std::to_string(surface.triangleToInputFace[face.idx()]) + " (vertices " + corners + "), is " +
              numberText(thinnest) + " times as high as its longest side; dissolve such triangles (Blender: "
              "Mesh > Clean Up > Degenerate Dissolve with a larger merge distance, or Repair Mesh for Layout "
              "in the QuadMatch panel)";
    }
  }
  return where;
}

void runLayoutOnce(const SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options,
                   const Context& context, LayoutResult& result) {
  options.validate();
  result.completed = Stage::Read;
  if (options.stopAfter == Stage::Read) return;

  context.report("field", 0.0);
  Stopwatch fieldClock;
  StepSeconds fieldSetup;
  StepTimer fieldSteps(fieldSetup);
  result.features = detectFeatures(surface.mesh, sharpEdges, options.features, &surface.triangleToInputFace);
  fieldSteps.end("features");
  const FaceFrames frames = computeFaceFrames(surface.mesh);
  fieldSteps.end("frames");
  // Pure quad input: the quads are the field and the parameterization (exact unit-square charts).
  std::optional<Parameterization> quadCharts;
  std::optional<GivenParameterization> given;
  if (!options.givenUV.empty() && !options.givenField.empty())
    throw InputError("give either a cross field or a parameterization, not both (the field follows from the uv)");
  if (!options.givenUV.empty()) {
    given = analyzeGivenUV(surface, frames, options.givenUV);
    result.field = computeCrossField(surface.mesh, frames, *result.features, options.field, context, &given->power);
    setIndices(surface.mesh, given->index4, *result.field);  // the map's own cones, exact
  } else if (options.useQuadStructure && isPureQuad(surface) && options.givenField.empty() &&
             quadsAreALayout(surface, options, result)) {
    quadCharts = quadParameterization(surface, *result.quadStructure, frames, *result.features);
    result.field = quadCrossField(surface, *result.quadStructure, *quadCharts, *result.features);
  } else if (!options.givenField.empty()) {
    const std::vector<Complex> given = powerFieldFromDirections(surface.mesh, frames, surface.triangleToInputFace,
                                                                surface.info.faces, options.givenField);
    result.field = computeCrossField(surface.mesh, frames, *result.features, options.field, context, &given);
  } else {
    result.field = computeCrossField(surface.mesh, frames, *result.features, options.field, context);
  }
  if (options.field.dipoleRadius > 0 && (given || quadCharts || !options.givenField.empty()))
    result.pairsNotCancelledBecause = given        ? "the parameterization is given, and with it the singularities"
                                      : quadCharts ? "the field follows the quads, which fix the singularities"
                                                   : "the cross field is given, and with it the singularities";
  result.timings.emplace_back("field", fieldClock.seconds());
  result.field->stepSeconds.insert(result.field->stepSeconds.begin(), fieldSetup.begin(), fieldSetup.end());
  result.completed = Stage::Field;
  context.report("field", 0.15);
  if (options.stopAfter == Stage::Field) return;

  Stopwatch paramClock;
  ParameterizationOptions paramOptions;
  paramOptions.sizing = options.sizing;
  paramOptions.stiffeningIterations = options.stiffeningIterations;
  paramOptions.unfoldAnywhere = options.unfoldAnywhere;
  if (given) {
    paramOptions.givenGradients = std::move(given->gradients);
    paramOptions.givenRotation = std::move(given->rotation);
    paramOptions.givenUnit = given->unit;
  }
  if (quadCharts)
    result.parameterization = std::move(*quadCharts);
  else {
    // A crack of zero width or a mesh far from the origin (intake's warnings) is the likely cause of
    // a parameterization that fails outright: said so, as bad input, instead of an internal error.
    auto parameterize = [&] {
      try {
        return computeParameterization(surface.mesh, frames, *result.features, *result.field, paramOptions, context);
      } catch (const SolverError& e) {
        const std::string where = whyTheParameterizationFailed(surface, result);
        if (where.empty()) throw;
        throw InputError("the parameterization failed (" + std::string(e.what()) + ")" + where);
      }
    };
    result.parameterization = parameterize();
    {  // a torus: again with its periods axis-aligned, so that its isolines close
      // A given map's periods only where they are on the axes up to rounding (Blender's torus with its
      // own UV map, 1e-8 off in float: its forced vertex's isolines wound on to the spiral stop).
      paramOptions.zeroTranslations = axisAlignedPeriods(surface.mesh, *result.field, *result.features,
                                                         *result.parameterization, given ? 1e-6 : 1.0);
      if (!paramOptions.zeroTranslations.empty()) {
        // Held periods can fold the map where creases do not run along the torus's axes (a noisy
        // faceted torus: 274 flipped triangles, and no isoline of the forced vertex traceable, no
        // layout): kept only when they fold no more than the free solve.
        Parameterization aligned = parameterize();
        if (aligned.flippedTriangles <= result.parameterization->flippedTriangles)
          result.parameterization = std::move(aligned);
      }
    }
  }
  result.ports = computePorts(surface.mesh, *result.field, *result.parameterization);
  result.timings.emplace_back("parameterization", paramClock.seconds());
  result.completed = Stage::Parameterization;
  context.report("parameterization", 0.35);
  if (options.stopAfter == Stage::Parameterization) return;

  buildGraphAndSolve(surface, options, graphOptionsFor(surface, options.rho, options.lmaxFactor), context, result);
}

double matchingSecondsOf(const LayoutResult& result) {
  double seconds = 0;
  for (const auto& [name, s] : result.timings)
    if (name == "matching" || name == "lifted_spiral_stop") seconds += s;  // (the latter: at most)
  return seconds;
}

/// The graph grown again with `graphOptions` from the same field and parameterization, and solved;
/// the better layout is kept in `result` (returns whether it was the new one). `what` names the
/// attempt in the progress; `timing` is the entry that counts the discarded attempt's seconds.
/// Throws only CancelledError: a failure of the new attempt leaves the first layout (`failure` says why).
bool regrowGraph(const SurfaceMesh& surface, const LayoutOptions& options, const GraphOptions& graphOptions,
                 const std::string& what, const char* timing, double matchingSpentElsewhere, double maxSeconds,
                 const Context& context, LayoutResult& result, std::string& failure) {
  double firstSeconds = 0;  // the first graph, to its layout
  for (const auto& [name, seconds] : result.timings)
    if (name == "layout_stage") firstSeconds += seconds;
  LayoutOptions grownOptions = options;
  grownOptions.timeLimit = std::min(
      maxSeconds, std::max(0.1 * options.timeLimit, options.timeLimit - matchingSecondsOf(result) - matchingSpentElsewhere));
  LayoutResult grown;
  grown.features = std::move(result.features);
  grown.field = std::move(result.field);
  grown.quadStructure = std::move(result.quadStructure);
  grown.parameterization = std::move(result.parameterization);
  grown.ports = std::move(result.ports);
  grown.timings = timingsCarriedToRegrownGraph(result.timings);
  grown.otherGuidanceTried = result.otherGuidanceTried;
  grown.otherGuidanceKept = result.otherGuidanceKept;
  grown.otherGuidanceError = result.otherGuidanceError;
  grown.spiralStopLifted = result.spiralStopLifted;
  grown.spiralStopLiftedKept = result.spiralStopLiftedKept;
  grown.spiralStopMatching = result.spiralStopMatching;
  auto giveBack = [&] {
    result.features = std::move(grown.features);
    result.field = std::move(grown.field);
    result.quadStructure = std::move(grown.quadStructure);
    result.parameterization = std::move(grown.parameterization);
    result.ports = std::move(grown.ports);
  };
  const Context grownContext = context.forAttempt(what);
  Stopwatch grownClock;
  try {
    buildGraphAndSolve(surface, grownOptions, graphOptions, grownContext, grown);
  } catch (const CancelledError&) {
    giveBack();
    throw;
  } catch (const std::exception& e) {
    giveBack();  // the first layout stands
    failure = e.what();
    result.timings.emplace_back(timing, grownClock.seconds());
    return false;
  }
  const bool keepGrown = layoutBadness(grown) < layoutBadness(result);
  if (keepGrown) {
    result = std::move(grown);
    result.timings.emplace_back(timing, firstSeconds);  // the discarded attempt
  } else {
    giveBack();
    result.timings.emplace_back(timing, grownClock.seconds());
  }
  return keepGrown;
}

void liftSpiralStop(const SurfaceMesh& surface, const LayoutOptions& options, double matchingSpentElsewhere,
                    double maxSeconds, const Context& context, LayoutResult& result) {
  if (!options.liftSpiralStop || result.matchingInfeasibleBecause.empty() || !result.graph || result.spiralStopLifted)
    return;
  // The graph with the spiral stop has no conflict-free perfect matching. The paper stops an
  // isoline when it starts to spiral (eq. 2-3) to keep G small, and names its first approach, every
  // isoline grown to Lmax, as the one that "will produce enough edges in G": that graph is built
  // and solved, and the better layout kept. The typical cause (Sword): a close 3-5 pair on a
  // cylinder, whose isolines come back after one turn with a pitch of a few hundredths, so one of
  // its ports keeps a single candidate, which conflicts with every candidate of another port.
  const GraphOptions lmaxOnly = graphOptionsFor(surface, 0.0, options.lmaxFactor);  // rho 0: no spiral stop
  const std::string firstDiagnosis = result.matchingInfeasibleBecause;
  std::string failure;
  const bool kept = regrowGraph(surface, options, lmaxOnly, "without the spiral stop", "lifted_spiral_stop",
                                matchingSpentElsewhere, maxSeconds, context, result, failure);
  result.spiralStopLifted = true;
  result.spiralStopLiftedKept = kept;
  result.spiralStopMatching =
      failure.empty() ? firstDiagnosis : firstDiagnosis + " (the graph without it failed: " + failure + ")";
}

void lengthenIsolines(const SurfaceMesh& surface, const LayoutOptions& options, double matchingSpentElsewhere,
                      const Context& context, LayoutResult& result) {
  if (!options.liftSpiralStop || !result.spiralStopLifted || result.matchingInfeasibleBecause.empty() ||
      !result.graph || result.isolinesLengthened)
    return;
  // Still no conflict-free perfect matching with every isoline grown to Lmax (3 diagonals): on a CAD
  // part whose creases are isolines, the partners of some ports lie further along them (Block at 45
  // degrees: valid with 4 diagonals). The graph is grown once more to twice Lmax and solved, its
  // matching in half the time limit at most (a quarter was too short for Block at 45 degrees when
  // two runs shared the machine: not valid in 7.5 s, valid in 2 s with the longer cap); its layout
  // is kept when it is better (valid rather than not), though longer isolines make more patches.
  const GraphOptions longer = graphOptionsFor(surface, 0.0, 2 * options.lmaxFactor);
  const std::string diagnosis = result.matchingInfeasibleBecause;
  std::string failure;
  const bool kept = regrowGraph(surface, options, longer, "isolines to twice Lmax", "longer_isolines",
                                matchingSpentElsewhere, 0.5 * options.timeLimit, context, result, failure);
  result.isolinesLengthened = true;
  result.isolinesLengthenedKept = kept;
  result.lengthenedBecause = failure.empty() ? diagnosis : diagnosis + " (the longer graph failed: " + failure + ")";
}

void buildGraphAndSolve(const SurfaceMesh& surface, const LayoutOptions& options, const GraphOptions& graphOptions,
                        const Context& context, LayoutResult& result) {
  Stopwatch graphClock;
  result.graph = buildSingularityGraph(surface.mesh, *result.features, *result.parameterization, *result.ports,
                                       graphOptions, context);
  result.timings.emplace_back("graph", graphClock.seconds() - result.graph->conflictsTimeS);
  result.timings.emplace_back("conflicts", result.graph->conflictsTimeS);
  result.solvedByAlpha.clear();  // the solves kept are solves of this graph: none yet
  // The candidates' separatrix check (CandidateCheck) runs beside the first matching solve, which
  // does not need it: an untraceable edge that the matching chose is forbidden and that solve done
  // again (rare: Rotor among the shared meshes). Fertility's layout stage 0.287 -> 0.255 s.
  CandidateCheck check(surface, result);
  if (options.stopAfter == Stage::Graph) {
    onTwoThreads([&](int) { check.run(); });
    check.apply(result);
    result.timings.emplace_back("layout_stage", graphClock.seconds());
    result.completed = Stage::Graph;
    context.report("graph", 0.6);
    return;
  }
  result.completed = Stage::Graph;
  context.report("graph", 0.6);
  solveLayoutWith(surface, options, context, result, &check, graphClock);
}

}  // namespace

void solveLayout(const SurfaceMesh& surface, const LayoutOptions& options, const Context& context,
                 LayoutResult& result) {
  solveLayoutWith(surface, options, context, result, nullptr, Stopwatch());
}

namespace {
/// "3, 17, 40": vertices, ascending, the first 10 (a scan with thousands of edges marked sharp had
/// 167 and 141 of them in one message).
std::string vertexList(const std::set<int>& vertices) {
  std::string list;
  size_t listed = 0;
  for (int v : vertices) {
    if (listed++ == 10) return list + " and " + std::to_string(vertices.size() - 10) + " more";
    list += (list.empty() ? "" : ", ") + std::to_string(v);
  }
  return list;
}

/// Why the field or the parameterization likely left no perfect matching ("; ..." or ""): a
/// singularity no quad layout can surround, else singularities whose ports are wrong because the
/// parameterization folds or wraps round them.
std::string likelyCause(const LayoutResult& result) {
  // (An lmax-factor of 1e-3: all 80 isolines of a cup stopped at once, and nothing could be matched.
  // Not on a graph grown without the spiral stop, whose isolines all run to Lmax.)
  if (result.graph && !result.spiralStopLiftedKept && !result.graph->traces.empty() &&
      2 * result.graph->stoppedByLmax >= result.graph->traces.size())
    return "; " + std::to_string(result.graph->stoppedByLmax) + " of " + std::to_string(result.graph->traces.size()) +
           " isolines stopped at their longest length, Lmax, before they met enough other ports: raise the "
           "lmax-factor (CLI: --lmax-factor; the default is 3)";
  if (result.field)
    for (const Singularity& s : result.field->singularities)
      if (!s.boundary && s.index4 >= 3)
        return "; the cross field has a singularity of index +" + std::to_string(s.index4) + "/4 at vertex " +
               std::to_string(s.vertex) + " (valence " + std::to_string(s.valence) +
               ": no quad layout can surround it): try a curvature alignment of 0 (CLI: --curvature-alignment 0) "
               "or a more even triangulation there";
  if (!result.ports || result.ports->countMismatches == 0 || !result.parameterization || !result.features) return "";
  const Features& features = *result.features;
  std::string cause = "; " + std::to_string(result.ports->countMismatches) +
                      " singularities have the wrong number of ports (at vertices " +
                      vertexList({result.ports->mismatchedVertices.begin(), result.ports->mismatchedVertices.end()}) +
                      ": the parameterization folds or wraps wrongly round them, " +
                      std::to_string(result.parameterization->flippedTriangles) + " flipped triangles)";
  const size_t sharp = features.userSharp + features.angleSharp;
  if (sharp == 0)
    return cause + ": try a more even triangulation or a curvature alignment of 0 (CLI: --curvature-alignment 0)";
  // Constraint edges at odd angles to each other (a poked grid with every face's own material):
  // no cross field follows both edges of such a face.
  const size_t odd = result.field ? result.field->conflictingConstraintFaces : 0;
  return cause + ": the " + std::to_string(sharp) + " sharp edges constrain it more than it can follow" +
         (odd > 0 ? " (" + std::to_string(odd) + " faces have two of them neither parallel nor at right angles)" : "") +
         "; mark fewer edges sharp (a larger sharp angle" +
         (odd > 0 ? kFewerConstraintsInBlender : "") + ")";
}

void solveLayoutWith(const SurfaceMesh& surface, const LayoutOptions& options, const Context& context,
                     LayoutResult& result, CandidateCheck* pendingCheck, const Stopwatch& stageClock) {
  if (!result.graph) throw InputError("solveLayout needs the graph stage's result");
  options.validate();
  std::optional<std::vector<int>> previousChoice;
  std::vector<std::array<int, 2>> previousRows;
  if (result.matching) {
    if (!result.matching->chosen.empty()) previousChoice = result.matching->chosen;
    previousRows = result.matching->conflictRowPairs;
  }
  result.matching.reset();
  result.separatrices.reset();
  result.patches.reset();
  result.matchingResolves = 0;
  result.conflictsRelaxed = false;
  result.violatedConflicts = 0;
  result.portsLeftOpen.clear();
  result.portsSharedByCreases.clear();
  result.failure.clear();
  result.invalidBecause.clear();
  result.matchingInfeasibleBecause.clear();
  result.completed = Stage::Graph;
  auto& timings = result.timings;
  timings.erase(std::remove_if(timings.begin(), timings.end(),
                               [](const auto& t) {
                                 return t.first == "matching" || t.first == "layout" || t.first == "layout_stage";
                               }),
                timings.end());
  result.reusedSolve = false;
  const auto solveKey = std::make_pair(options.alpha, options.timeLimit);
  if (auto kept = result.solvedByAlpha.find(solveKey);
      kept != result.solvedByAlpha.end() && options.stopAfter == Stage::Layout) {
    const SolvedLayout& s = kept->second;
    result.matching = s.matching;
    result.separatrices = s.separatrices;
    result.patches = s.patches;
    result.matchingResolves = s.matchingResolves;
    result.conflictsRelaxed = s.conflictsRelaxed;
    result.violatedConflicts = s.violatedConflicts;
    result.portsLeftOpen = s.portsLeftOpen;
    result.portsSharedByCreases = s.portsSharedByCreases;
    result.failure = s.failure;
    result.invalidBecause = s.invalidBecause;
    result.completed = s.completed;
    result.layoutSteps = s.layoutSteps;
    result.reusedSolve = true;
    timings.emplace_back("matching", 0.0);
    timings.emplace_back("layout", 0.0);
    timings.emplace_back("layout_stage", stageClock.seconds());
    context.report("layout", 0.95);
    return;
  }
  // Matching, then the geometry of the chosen separatrices and the patches; an edge that cannot be
  // traced is forbidden, a non-quad patch becomes a no-good, and the matching is solved again (a few
  // rounds, stopping when they stop improving).
  MatchingOptions matchingOptions;
  matchingOptions.alpha = options.alpha;
  matchingOptions.timeLimit = options.timeLimit;
  matchingOptions.nearOptimalGap = options.mipGap;
  if (previousChoice) matchingOptions.hint = *previousChoice;  // a re-solve with another alpha
  matchingOptions.initialConflictRows = previousRows;
  double matchingSeconds = 0.0, layoutSeconds = 0.0, traceSeconds = 0.0;
  // The matching options for a fallback whose layout is not valid whatever its matching (ports left
  // open, conflicts relaxed): what is left of the time limit, at most 5 s.
  auto optionsForAnInvalidLayout = [&] {
    MatchingOptions quick = matchingOptions;
    quick.timeLimit = std::clamp(options.timeLimit - matchingSeconds, 0.5, 5.0);
    return quick;
  };
  MatchingGraph graph = result.graph->graph;
  // Two creases that leave a singularity by one port: the parameterization folds there. Both stay
  // curves of the layout (the patch between them is not a quad, reported) instead of no layout
  // (Screwdriver and Sharp sphere at 30 degrees).
  result.portsSharedByCreases = splitPortsSharedByFixedEdges(graph);
  // Each round's layout is built and the best one kept: valid first, then fewest non-quad patches,
  // then fewest rejected separatrices.
  auto score = [](const PatchLayout& p, const SeparatrixGeometry& g) {
    return std::make_tuple(p.valid ? 0 : 1, p.nonQuadPatches + p.nonDiskPatches, g.rejected.size());
  };
  // The first solve, beside the candidate check (the thread done first helps with the check). When
  // its matching has an untraceable edge, it is solved again without them (a re-solve from it); the
  // first is kept if that finds nothing in the time left (the tracing then rejects the edge).
  auto solveBesideCheck = [&](bool& untraceableForbidden) {
    MatchingResult solved;
    onTwoThreads([&](int part) {
      if (part == 0) solved = solveMatching(graph, matchingOptions, context);
      pendingCheck->run();
    });
    pendingCheck->apply(result);
    pendingCheck = nullptr;
    for (int e : result.untraceableEdges) graph.edges[e].forbidden = true;
    untraceableForbidden = false;
    std::vector<char> chosen(graph.edges.size(), 0);
    for (int e : solved.chosen) chosen[e] = 1;
    if (std::none_of(result.untraceableEdges.begin(), result.untraceableEdges.end(), [&](int e) { return chosen[e]; }))
      return solved;
    // At least a tenth of the limit: when the first solve used it all, 0.5 s did not even cover a
    // large graph's set-up (Cheese: its 3.5 million conflicts indexed, one blossom 0.45 s), the re-solve
    // found nothing, and the layout kept a rejected separatrix (2 non-quad patches).
    matchingOptions.timeLimit = std::max({0.5, 0.1 * options.timeLimit, options.timeLimit - solved.timeS});
    matchingOptions.initialConflictRows = solved.conflictRowPairs;
    matchingOptions.hint = solved.chosen;
    MatchingResult again = solveMatching(graph, matchingOptions, context);
    ++result.matchingResolves;
    if (again.chosen.empty()) {
      matchingSeconds += again.timeS;
      return solved;
    }
    matchingSeconds += solved.timeS;
    untraceableForbidden = true;
    return again;
  };
  const std::vector<LayoutCurve> featureLoops =
      result.features ? closedFeatureLoops(surface.mesh, *result.features, *result.ports) : std::vector<LayoutCurve>{};
  int roundsWithoutGain = 0;
  for (int round = 0; round < 6; ++round) {
    matchingOptions.timeLimit = std::max(0.5, options.timeLimit - matchingSeconds);
    bool untraceableForbidden = true;  // in the graph that `solved` comes from
    MatchingResult solved = pendingCheck ? solveBesideCheck(untraceableForbidden)
                                         : solveMatching(graph, matchingOptions, context);
    matchingSeconds += solved.timeS;
    matchingOptions.initialConflictRows = solved.conflictRowPairs;  // the next round starts with them
    if (!solved.chosen.empty()) matchingOptions.hint = solved.chosen;
    // (Solved with the untraceable candidates allowed: giving them back cannot help.)
    if (round == 0 && untraceableForbidden && solved.chosen.empty() && !solved.unmatchablePorts.empty() &&
        !result.untraceableEdges.empty()) {
      // Without the untraceable candidates some port has no partner: give them back, so that the
      // user gets a layout (its ports without a separatrix make it fail validation, reported).
      for (int e : result.untraceableEdges) graph.edges[e].forbidden = false;
      MatchingResult retry = solveMatching(graph, matchingOptions, context);
      matchingSeconds += retry.timeS;
      if (!retry.chosen.empty()) {
        retry.message = "untraceable candidates allowed back (" + solved.message + "): " + retry.message;
        solved = std::move(retry);
      }
    }
    if (round == 0 && solved.chosen.empty() && solved.status == MatchingStatus::Infeasible)
      result.matchingInfeasibleBecause = solved.message;
    if (round == 0 && solved.chosen.empty() && !solved.unmatchablePorts.empty()) {
      // No perfect matching exists (typically ports that a fold of the parameterization round a
      // crease's corner put wrong): the fewest ports are left without a separatrix and the rest
      // matched, so that the user gets a layout; its patches at those ports are not quads, and
      // validation reports them. (Mech holes shark at 45 degrees: 4 of 388 ports.)
      const std::vector<int> open = portsToLeaveOpen(graph, options.alpha);
      // (Not when no separatrix would be left: a torus whose only, forced, vertex's 4 ports have no
      // partner is one patch that is no disk, which says less than the error.)
      if (!open.empty() && open.size() < graph.realPortCount()) {
        for (int p : open) graph.ports[size_t(p)].isVirtual = true;
        // (Screwdriver at 30 degrees, surface guidance: with the whole limit, 61 s of search.)
        MatchingResult retry = solveMatching(graph, optionsForAnInvalidLayout(), context);
        matchingSeconds += retry.timeS;
        if (retry.unmatchablePorts.empty()) {  // (else the graph goes back as it was)
          retry.message = std::to_string(open.size()) + " ports left open (" + solved.message + "): " + retry.message;
          solved = std::move(retry);
          result.portsLeftOpen = open;
        } else {
          for (int p : open) graph.ports[size_t(p)].isVirtual = false;
        }
      }
    }
    if (solved.chosen.empty() && !graph.conflicts.empty() && solved.unmatchablePorts.empty() && round == 0) {
      // No conflict-free perfect matching (or none found in time): fall back to the matching that
      // violates the fewest conflicts, so the user gets a layout; validation reports its non-quad patches.
      size_t violations = 0;
      MatchingResult fallback = solveMatchingFewestConflicts(graph, optionsForAnInvalidLayout(), context, &violations);
      matchingSeconds += fallback.timeS;
      if (!fallback.chosen.empty()) {
        fallback.message = "conflicts relaxed (" + fallback.message + "): " + solved.message;
        solved = std::move(fallback);
        result.conflictsRelaxed = true;
        result.violatedConflicts = violations;  // (no rounds follow: see the end of the loop)
      }
    }
    if (round > 0 && solved.chosen.empty()) break;  // nothing better: keep the previous round
    if (options.stopAfter == Stage::Matching || solved.chosen.empty()) {
      result.matching = std::move(solved);
      break;
    }
    Stopwatch traceClock;
    SeparatrixGeometry curves = traceChosenSeparatrices(surface.mesh, *result.parameterization, *result.ports,
                                                        *result.graph, solved.chosen);
    traceSeconds += traceClock.seconds();
    // The closed creases without singularities are curves too, where the layout is valid with them
    // and no patch they bound is flawed: a loop is an isoline, so it crosses a diagonal separatrix at
    // a skew angle (Joint's hole rims, all taken: RSD 5.2 -> 15.6 %). All at once first, then up
    // to twice more without the loops that bound a flawed patch (each try costs a layout). When the layout has
    // flawed patches of its own, a valid try is kept if it has no more distorted corners than none.
    std::optional<std::pair<PatchLayout, SeparatrixGeometry>> withLoops, validTry;
    std::vector<LayoutCurve> loops = featureLoops;
    for (int attempt = 0; attempt < 3 && !loops.empty() && !withLoops; ++attempt) {
      SeparatrixGeometry g = curves;
      g.curves.insert(g.curves.end(), loops.begin(), loops.end());
      PatchLayout cut = buildPatchLayout(surface.mesh, *result.parameterization, g, context);
      if (!cut.valid) break;
      cut.featureLoops = loops.size();
      std::vector<LayoutCurve> unsuspected;
      for (const LayoutCurve& loop : loops)
        if (!std::binary_search(cut.curvesOfFlawedPatches.begin(), cut.curvesOfFlawedPatches.end(), loop.edge))
          unsuspected.push_back(loop);
      const bool clean = unsuspected.size() == loops.size();
      if (clean) withLoops.emplace(std::move(cut), std::move(g));
      else if (!validTry) validTry.emplace(std::move(cut), std::move(g));
      loops = std::move(unsuspected);
    }
    PatchLayout patches = withLoops ? std::move(withLoops->first)
                                    : buildPatchLayout(surface.mesh, *result.parameterization, curves, context);
    if (withLoops) curves = std::move(withLoops->second);
    else if (validTry && patches.valid && validTry->first.distortedCorners <= patches.distortedCorners) {
      patches = std::move(validTry->first);
      curves = std::move(validTry->second);
    }
    layoutSeconds += traceClock.seconds();
    const bool better = !result.patches || score(patches, curves) < score(*result.patches, *result.separatrices);
    const bool done = curves.rejected.empty() && patches.valid;
    for (int e : curves.rejected) graph.edges[e].forbidden = true;
    // A non-quad patch: forbid the combination of the separatrices around it (a no-good row). But a
    // separatrix on the boundary of several bad patches (typically a long one that a near-diagonal
    // neighbour crosses on both sides) is forbidden outright: one variable less is a far easier
    // re-solve than no-goods, which drive the integer program into new conflicts.
    std::map<int, int> badPatchesOfEdge;
    for (const auto& around : patches.nonQuadBoundaries)
      for (int e : around)
        if (!graph.edges[e].fixed) ++badPatchesOfEdge[e];
    int shared = -1, sharedCount = 1;
    for (const auto& [e, count] : badPatchesOfEdge)
      if (count > sharedCount) {
        shared = e;
        sharedCount = count;
      }
    if (shared >= 0) graph.edges[shared].forbidden = true;
    for (const auto& around : patches.nonQuadBoundaries) {
      if (shared >= 0 && std::find(around.begin(), around.end(), shared) != around.end()) continue;
      std::vector<int> free;
      for (int e : around)
        if (!graph.edges[e].fixed) free.push_back(e);
      if (!free.empty()) graph.noGoods.push_back(free);
    }
    if (better) {
      result.matching = std::move(solved);
      result.separatrices = std::move(curves);
      result.patches = std::move(patches);
      roundsWithoutGain = 0;
    } else if (++roundsWithoutGain >= 2) {
      break;  // the no-goods are not leading anywhere (e.g. a flip in the parameterization)
    }
    // After the fallback that violates conflicts, no-good rounds never gave a valid layout (five runs
    // over the shared meshes: Armadillo, Cheese, Dragon, Hand, Sword, ...): the time they took (up to
    // the whole limit) goes to the other remedies instead (the other guidance, the grown graph).
    // Nor can they make one valid with ports left open or shared by two creases: their patches stay
    // flawed whatever the rest is.
    if (done || result.patches->valid || result.conflictsRelaxed || !result.portsLeftOpen.empty() ||
        !result.portsSharedByCreases.empty())
      break;
    ++result.matchingResolves;
  }
  result.timings.emplace_back("matching", matchingSeconds);
  result.completed = Stage::Matching;
  context.report("matching", 0.8);
  if (options.stopAfter == Stage::Matching) {
    result.timings.emplace_back("layout_stage", stageClock.seconds());
    return;
  }

  // Layout: the separatrices' geometry, the split mesh, the patches and their validation were built
  // with the matching above; what is left are the per-patch UVs and seamless sizes.
  Stopwatch layoutClock;
  if (result.patches) {
    computePatchUVs(surface.mesh, *result.parameterization, *result.patches);
    result.completed = Stage::Layout;
  }
  result.timings.emplace_back("layout", layoutClock.seconds() + layoutSeconds);
  result.timings.emplace_back("layout_stage", stageClock.seconds());
  result.layoutSteps = {{"trace", traceSeconds}, {"split_and_patches", layoutSeconds - traceSeconds},
                        {"uvs", layoutClock.seconds()}};
  context.report("layout", 0.95);
  if (!result.patches && result.matching && result.matching->chosen.empty() && result.graph->graph.realPortCount() == 0) {
    // Nothing to match is no failure of the matching: no separatrix starts anywhere (a disk given a
    // UV map whose rim crosses its isolines: the default UV map of Blender's filled circle).
    result.failure = "no layout: no separatrix starts anywhere (the cross field has " +
                     std::to_string(result.field ? result.field->singularities.size() : 0) +
                     " singularities and no ports), so the surface would be one patch without corners" +
                     rimAcrossTheField(surface, result);
  } else if (!result.patches) {
    result.failure = "no layout: the matching found no solution (" +
                     (result.matching ? result.matching->message : std::string("no graph")) + ")";
    result.failure += likelyCause(result);
  } else if (!result.patches->valid) {
    std::string& why = result.invalidBecause;
    auto verticesOf = [&](const std::vector<int>& ports) {
      std::set<int> vertices;
      for (int p : ports) vertices.insert(result.graph->graph.ports[size_t(p)].vertex);
      return vertexList(vertices);
    };
    if (!result.portsLeftOpen.empty())
      why = "the graph has no perfect matching: " + std::to_string(result.portsLeftOpen.size()) +
            " singularity ports (the fewest that let the rest be matched; at vertices " +
            verticesOf(result.portsLeftOpen) + ") were left without a separatrix, so the patches at them are not quads";
    if (!result.portsSharedByCreases.empty())
      why += (why.empty() ? "" : "; ") + std::to_string(result.portsSharedByCreases.size()) +
             " singularity ports are each the start of two creases (at vertices " +
             verticesOf(result.portsSharedByCreases) + "), so the patches between them are not quads";
    if (result.patches->splitTrianglesLeftOut + result.patches->splitBrokenCuts > 0)
      why += (why.empty() ? "" : "; ") + std::string("the mesh could not be split cleanly along the curves (") +
             std::to_string(result.patches->splitTrianglesLeftOut) + " triangles left out, " +
             std::to_string(result.patches->splitBrokenCuts) +
             " broken cuts: the map lost precision, e.g. on a mesh far from the origin or with nearly collapsed "
             "triangles)";
    if (result.conflictsRelaxed)
      why += (why.empty() ? "" : "; ") + std::string("no conflict-free matching was found, so ") +
             std::to_string(result.violatedConflicts) + " conflicts between separatrices were allowed";
    if (why.empty())
      why = std::to_string(result.patches->badPatches.size()) +
            " patches are not quad disks after the matching's re-solves (try another alpha)";
    else
      why += likelyCause(result);
    why += rimAcrossTheField(surface, result);
  }
  const bool solved = result.matching && (result.matching->status == MatchingStatus::Optimal ||
                                          result.matching->status == MatchingStatus::NearOptimal);
  if (solved && result.completed == Stage::Layout) {
    const size_t keep = 6;  // each holds a split mesh: a few alphas, the oldest dropped
    long sequence = 0;
    for (const auto& entry : result.solvedByAlpha) sequence = std::max(sequence, entry.second.sequence + 1);
    if (result.solvedByAlpha.size() >= keep)
      result.solvedByAlpha.erase(std::min_element(result.solvedByAlpha.begin(), result.solvedByAlpha.end(),
                                                  [](const auto& a, const auto& b) {
                                                    return a.second.sequence < b.second.sequence;
                                                  }));
    result.solvedByAlpha[solveKey] = {result.matching,          result.separatrices, result.patches,
                                      result.matchingResolves,  result.conflictsRelaxed, result.violatedConflicts,
                                      result.portsLeftOpen,           result.portsSharedByCreases,
                                      result.invalidBecause,
                                      result.failure,           result.completed,       result.layoutSteps,
                                      sequence};
  }
}
}  // namespace

nlohmann::json infoJson(const MeshInfo& info) {
  return {{"vertices", info.vertices},
          {"input_vertices", info.inputVertices},
          {"faces", info.faces},
          {"triangles", info.triangles},
          {"edges", info.edges},
          {"face_type", faceTypeName(info.faceType)},
          {"components", info.components},
          {"boundary_loops", info.boundaryLoops},
          {"boundary_edges", info.boundaryEdges},
          {"euler_characteristic", info.eulerCharacteristic},
          {"genus", info.genus},
          {"bbox_diagonal", info.bboxDiagonal},
          {"feature_split_edges", info.featureSplitEdges},
          {"region_split_edges", info.regionSplitEdges},
          {"region_split_faces", info.regionSplitFaces},
          {"warnings", info.warnings}};
}

namespace {
/// Seconds per step (steps of the same name, e.g. one per connected component, are added up).
nlohmann::json stepsJson(const StepSeconds& steps) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [step, seconds] : steps) out[step] = out.value(step, 0.0) + seconds;
  return out;
}

nlohmann::json badPatchesJson(const PatchLayout& layout) {
  nlohmann::json list = nlohmann::json::array();
  // (nonQuadBoundaries lists the same patches in the same order: the graph edges around each.)
  for (size_t k = 0; k < layout.badPatches.size(); ++k) {
    const auto& b = layout.badPatches[k];
    list.push_back({{"patch", b.patch}, {"corners", b.corners}, {"euler", b.euler}, {"distorted_angles_deg", b.distortedAngles}});
    if (k < layout.nonQuadBoundaries.size()) list.back()["separatrices"] = layout.nonQuadBoundaries[k];
  }
  return list;
}
}  // namespace

nlohmann::json layoutStats(const SurfaceMesh& surface, const LayoutResult& result) {
  nlohmann::json stats;
  stats["input"] = infoJson(surface.info);
  stats["completed_stage"] = stageName(result.completed);
  if (!result.notImplemented.empty()) stats["not_implemented"] = result.notImplemented;
  if (!result.failure.empty()) stats["failure"] = result.failure;
  stats["remedies"] = {{"start_deadline_s", result.remedyStartDeadlineS},
                       {"not_started_for_time", result.remediesNotStarted}};
  // The total is wall time (runSeconds). A name given more than once (a discarded attempt's time,
  // added at each attempt) is shown summed.
  const double total = runSeconds(result.timings);
  nlohmann::json timings = nlohmann::json::object();
  for (const auto& [name, seconds] : result.timings) timings[name] = timings.value(name, 0.0) + seconds;
  if (result.quadStructure) {
    const QuadStructure& q = *result.quadStructure;
    stats["quad"] = {{"used", true},
                     {"quads", surface.quads.size()},
                     {"irregular_vertices", q.irregularVertices.size()},
                     {"base_complex_separatrices", q.baseComplexSeparatrices},
                     {"base_complex_patches", q.baseComplexPatches}};
  } else if (!surface.quads.empty()) {
    stats["quad"] = {{"used", false}, {"quads", surface.quads.size()}};
    if (!result.quadsNotFollowedBecause.empty()) {
      stats["quad"]["irregular_vertices"] = result.quadIrregularVertices;
      stats["quad"]["not_followed_because"] = result.quadsNotFollowedBecause;
    }
  }
  if (result.field) {
    const CrossField& field = *result.field;
    nlohmann::json singularities = nlohmann::json::array();
    for (const auto& s : field.singularities)
      singularities.push_back(
          {{"vertex", s.vertex}, {"index4", s.index4}, {"valence", s.valence}, {"boundary", s.boundary}});
    stats["field"] = {{"singularities", singularities},
                      {"count", field.singularities.size()},
                      {"index_sum4", field.indexSum4},
                      {"feature_edges", result.features ? result.features->total : 0},
                      {"sharp_edges", result.features ? result.features->userSharp + result.features->angleSharp : 0},
                      {"sharp_noise_edges", result.features ? result.features->angleNoise : 0},
                      {"sharp_edges_let_go", result.features ? result.features->letGo : 0},
                      {"creases_let_go_tried", result.creasesLetGoTried},
                      {"creases_let_go_kept", result.creasesLetGoKept},
                      {"boundary_edges", result.features ? result.features->boundary : 0},
                      {"constrained_faces", std::count(field.constrained.begin(), field.constrained.end(), 1)},
                      {"conflicting_constraint_faces", field.conflictingConstraintFaces},
                      {"max_index_residual", field.maxIndexResidual},
                      {"guidance_dropped_faces", field.guidanceDroppedFaces},
                      {"stiffened_fan_rounds", field.stiffenedFans},
                      {"repaired_boundary_corners", field.repairedBoundaryCorners},
                      {"repaired_sharp_corners", field.repairedSharpCorners},
                      {"guidance", field.followsSmoothedCopy ? "smoothed copy" : "surface"},
                      {"curvature_disagreement_deg", field.curvatureDisagreementDeg},
                      {"smoothed_copy_singularities", field.smoothedCopySingularities},
                      {"spread_spike_vertices", field.spreadSpikeVertices},
                      {"cancelled_dipoles", field.cancelledDipoles},
                      {"smoothed_copy_cancelled_dipoles", field.smoothedCopyCancelledDipoles},
                      {"collapsed_faces", field.collapsedFaces},
                      {"other_guidance_tried", result.otherGuidanceTried},
                      {"other_guidance_kept", result.otherGuidanceKept},
                      {"other_guidance_error", result.otherGuidanceError},
                      {"pairs_kept_tried", result.uncancelledTried},
                      {"pairs_kept_kept", result.uncancelledKept},
                      {"pairs_not_cancelled_because", result.pairsNotCancelledBecause},
                      {"time_s", timings.value("field", 0.0)}};
    stats["field"]["steps_s"] = stepsJson(field.stepSeconds);
    if (field.index4.size() == surface.mesh.n_vertices()) {
      const RimSteps rims = findRimSteps(surface.mesh, field.index4);
      stats["field"]["jagged_rims"] = {
          {"loops", rims.jaggedLoops}, {"corners", rims.corners}, {"step_pairs", rims.stepPairs}};
      if (rims.jaggedLoops > 0)  // what the CLI's note and the add-on's summary say
        stats["field"]["jagged_rims"]["note"] =
            std::to_string(rims.jaggedLoops) + " boundary loops have jagged rims (" + std::to_string(rims.corners) +
            " corners, " + std::to_string(rims.stepPairs) +
            " pairs of opposite corners at most 2 edges apart), each corner starting separatrices (thin strips of "
            "patches); if they are holes of a scan, fill them first for a coarser layout (Blender: Mesh > Clean Up > "
            "Fill Holes)";
    }
  }
  if (result.parameterization) {
    const Parameterization& p = *result.parameterization;
    stats["parameterization"] = {{"flipped_triangles", p.flippedTriangles},
                                 {"flipped_near_singularities", p.flippedNearSingularities},
                                 {"flipped_at_singularities", p.flippedAtSingularities},
                                 {"max_transition_error", p.maxTransitionError},
                                 {"isoline_constraint_error", p.isolineConstraintError},
                                 {"non_exact_constraints", p.nonExactConstraints},
                                 {"exact_grid_denominator", p.exactGridDenominator},
                                 {"cut_edges", p.cutEdges},
                                 {"arcs", p.arcs},
                                 {"ports", result.ports ? result.ports->ports.size() : 0},
                                 {"port_count_mismatches", result.ports ? result.ports->countMismatches : 0},
                                 {"port_count_mismatch_vertices", result.ports ? result.ports->mismatchedVertices : std::vector<int>{}},
                                 {"winding_defects", p.windingDefects},
                                 {"winding_repairs", p.windingRepairs},
                                 {"unfold_tried", result.unfoldTried},
                                 {"unfold_kept", result.unfoldKept},
                                 {"forced_vertex", result.ports ? result.ports->forcedVertex : -1},
                                 {"aligned_periods", p.alignedPeriods},
                                 {"forced_vertices", result.ports ? result.ports->forcedVertices : std::vector<int>{}},
                                 {"stiffening_rounds", p.stiffeningRounds},
                                 {"global_hessian_entries", p.globalHessianEntries},
                                 {"local_hessian_entries", p.localHessianEntries},
                                 {"local_solves", p.localSolves},
                                 {"fan_regularized_singularities", p.fanRegularizedSingularities},
                                 {"positivity_passes", p.positivityPasses},
                                 {"local_rounds_out_of_budget", p.localRoundsOutOfBudget},
                                 {"given", p.given},
                                 {"given_deviation", p.givenDeviation},
                                 {"h", p.h},
                                 {"grid_bits", p.gridBits},
                                 {"time_s", timings.value("parameterization", 0.0)}};
    stats["parameterization"]["steps_s"] = stepsJson(p.stepSeconds);
  }
  if (result.graph) {
    const SingularityGraph& g = *result.graph;
    size_t real = g.graph.ports.size() - g.virtualPorts;
    stats["graph"] = {{"ports", real},
                      {"virtual_ports", g.virtualPorts},
                      {"edges", g.graph.edges.size()},
                      {"fixed_edges", g.fixedEdges},
                      {"conflicts", g.graph.conflicts.size()},
                      {"intersections", g.intersections},
                      {"open_separatrices", g.traces.size()},
                      {"stopped_by_spiral", g.stoppedBySpiral},
                      {"stopped_by_guard", g.stoppedByGuard},
                      {"loop_separatrices", g.loopSeparatrices},
                      {"stopped_by_lmax", g.stoppedByLmax},
                      {"stopped_at_boundary", g.stoppedAtBoundary},
                      {"stopped_at_singularity", g.stoppedAtSingularity},
                      {"avg_separatrix_length", g.averageSeparatrixLength},
                      {"time_s", timings.value("graph", 0.0)},
                      {"conflicts_time_s", g.conflictsTimeS},
                      {"untraceable_candidates", result.untraceableCandidates},
                      {"untraceable_because", result.untraceableBecause},
                      {"spiral_stop_lifted", result.spiralStopLifted},
                      {"spiral_stop_lifted_kept", result.spiralStopLiftedKept},
                      {"spiral_stop_matching", result.spiralStopMatching},
                      {"longer_isolines", result.isolinesLengthened},
                      {"longer_isolines_kept", result.isolinesLengthenedKept},
                      {"longer_isolines_matching", result.lengthenedBecause}};
  }
  if (result.matching) {
    stats["matching"] = matchingStats(*result.matching);
    stats["matching"]["resolves_after_rejection"] = result.matchingResolves;
    stats["matching"]["conflicts_relaxed"] = result.conflictsRelaxed;
    stats["matching"]["violated_conflicts"] = result.violatedConflicts;
    stats["matching"]["ports_left_open"] = result.portsLeftOpen.size();
    stats["matching"]["ports_shared_by_creases"] = result.portsSharedByCreases.size();
    stats["matching"]["reused_earlier_solve"] = result.reusedSolve;
  }
  if (result.separatrices && result.patches) {
    const PatchLayout& p = *result.patches;
    stats["layout"] = {{"curves", result.separatrices->curves.size()},
                       {"rejected_separatrices", result.separatrices->rejected.size()},
                       {"patches", p.patches},
                       {"valid", p.valid},
                       {"non_quad_patches", p.nonQuadPatches},
                       {"non_disk_patches", p.nonDiskPatches},
                       {"corners", p.corners},
                       {"distorted_corners", p.distortedCorners},
                       {"kinks", p.kinks},
                       {"self_crossings", p.selfCrossings},
                       {"feature_loops", p.featureLoops},
                       {"split_triangles_left_out", p.splitTrianglesLeftOut},
                       {"split_broken_cuts", p.splitBrokenCuts},
                       {"rsd_angles_percent", p.rsdAnglesPercent},
                       {"uv_flipped", p.uvFlipped},
                       {"uv_flipped_patches", p.uvFlippedPatches},
                       {"uv_angle_distortion", {{"mean", p.uvDistortion.angleMean}, {"p95", p.uvDistortion.angleP95}}},
                       {"uv_area_distortion", {{"mean", p.uvDistortion.areaMean}, {"p95", p.uvDistortion.areaP95}}},
                       {"uv_sized_angle_distortion",
                        {{"mean", p.uvSizedDistortion.angleMean}, {"p95", p.uvSizedDistortion.angleP95}}},
                       {"uv_sized_area_distortion",
                        {{"mean", p.uvSizedDistortion.areaMean}, {"p95", p.uvSizedDistortion.areaP95}}},
                       {"uv_collapsed", p.uvDistortion.collapsed},
                       {"uv_sized_collapsed", p.uvSizedDistortion.collapsed},
                       {"split_mesh_faces", p.mesh.n_faces()},
                       {"bad_patches", badPatchesJson(p)},
                       {"time_s", timings.value("layout", 0.0)}};
    stats["layout"]["steps_s"] = stepsJson(result.layoutSteps);
    if (!result.invalidBecause.empty()) stats["layout"]["invalid_because"] = result.invalidBecause;
  }
  timings["total"] = total;
  stats["timings_s"] = timings;
  stats["peak_memory_mb"] = peakMemoryMb();
  return stats;
}

double peakMemoryMb() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0;  // Linux reports kilobytes
}

}  // namespace quadmatch
