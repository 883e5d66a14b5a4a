// The pipeline map: options of every stage, the run function, and the stats JSON.
// Stages: read -> field -> parameterization -> graph -> matching -> layout.
#pragma once
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "quadmatch/context.h"
#include "quadmatch/cross_field.h"
#include "quadmatch/features.h"
#include "quadmatch/intake.h"
#include "quadmatch/ports.h"
#include "quadmatch/patch_layout.h"
#include "quadmatch/quad_input.h"
#include "quadmatch/separatrices.h"
#include "quadmatch/singularity_graph.h"

namespace quadmatch {

enum class Stage { Read, Field, Parameterization, Graph, Matching, Layout };
const char* stageName(Stage stage);
/// Parses "read", "field", ...; throws InputError naming the valid stages.
Stage parseStage(const std::string& name);
/// Parses "auto", "surface" or "smoothed"; throws InputError naming them.
FieldGuidance parseFieldGuidance(const std::string& name);

struct LayoutOptions {
  double alpha = 5.0;        ///< weight of the triangle height against its base (paper eq. 1)
  double rho = 10.0;         ///< spiral stop ratio (paper eq. 2-3)
  /// When the graph with the spiral stop has no conflict-free perfect matching (proven) and the
  /// layout is not valid: grow it again without the spiral stop, every isoline to Lmax, and solve.
  bool liftSpiralStop = true;
  double sizing = 0.01;      ///< parametric unit h as a fraction of the bounding diagonal
  double lmaxFactor = 3.0;   ///< Lmax = lmaxFactor x diagonal / h
  double timeLimit = 60.0;   ///< seconds for the matching solve
  /// A layout that is not valid is tried again in other ways (the remedies in runLayout, each a whole
  /// run: flips unfolded, another field guidance, singularity pairs kept), but such a remedy starts
  /// only within this many time limits of its run's start. The runs were bounded each, their number
  /// was not (bunny at a sharp angle of 20 degrees, 16 runs, 4 minutes at a 10 s limit). Creases let
  /// go (at most two rounds, for a cause the run diagnosed) always start, each a run with a window
  /// of its own.
  static constexpr double kRemedyStartLimits = 2.0;
  /// After 5 s the matching takes an incumbent within this relative gap of its bound
  /// (MatchingOptions::nearOptimalGap; 0 = search to the proof or the time limit).
  double mipGap = 0.01;
  FeatureOptions features;
  CrossFieldOptions field;
  int stiffeningIterations = 5;
  bool unfoldAnywhere = false;  ///< ParameterizationOptions::unfoldAnywhere (set by the remedy in runLayout)
  /// Pure quad input: use the quads as field and parameterization (paper section 7) instead of
  /// solving for them on the triangulation.
  bool useQuadStructure = true;
  /// ... but only where at most this fraction of its vertices is irregular. Beyond it the quads are a
  /// remesher's (Blender's voxel remesh: 38-46 %, the base complex about a patch per quad; the shared
  /// quad meshes at most 12 %), and the cross field on the triangulation lays it out (1 = always follow).
  /// (Only with more than 100 irregular vertices: a low-poly model's are mostly its corners.)
  double maxIrregularFraction = 0.25;
  /// A given cross field instead of the solved one: one 3D direction per input face (empty: solve).
  std::vector<std::array<double, 3>> givenField;
  /// A given periodic parameterization instead of the solved field and parameterization: uv per
  /// halfedge of the triangulated mesh (given_parameterization.h; empty: solve).
  std::vector<std::array<double, 2>> givenUV;
  Stage stopAfter = Stage::Layout;
  /// Split the edges between feature vertices, and those of regions between features short of inner
  /// vertices, before the field (refinement.h; prepareSurface).
  bool splitFeatureEdges = true;

  /// Throws InputError for an option out of its range.
  void validate() const;
};

/// What solveLayout produces from the graph for one alpha: kept so that going back to an alpha
/// already solved to optimality (a slider moved back and forth) costs nothing.
struct SolvedLayout {
  std::optional<MatchingResult> matching;
  std::optional<SeparatrixGeometry> separatrices;
  std::optional<PatchLayout> patches;
  int matchingResolves = 0;
  bool conflictsRelaxed = false;
  size_t violatedConflicts = 0;
  std::vector<int> portsLeftOpen;
  std::vector<int> portsSharedByCreases;
  std::string invalidBecause;
  std::string failure;
  Stage completed = Stage::Graph;
  std::vector<std::pair<std::string, double>> layoutSteps;
  long sequence = 0;  ///< when it was solved (the oldest is dropped first)
};

/// Stage (or remedy) name and its seconds, in the order they ran.
using Timings = std::vector<std::pair<std::string, double>>;

struct LayoutResult {
  std::optional<Features> features;
  std::optional<QuadStructure> quadStructure;      ///< set when the quads were used (pure quad input)
  /// Pure quad input whose quads were not followed although useQuadStructure asked (too irregular): why.
  std::string quadsNotFollowedBecause;
  size_t quadIrregularVertices = 0;                ///< pure quad input: its irregular vertices (followed or not)
  std::optional<CrossField> field;
  std::optional<Parameterization> parameterization;
  std::optional<PortSet> ports;
  std::optional<SingularityGraph> graph;
  std::optional<MatchingResult> matching;
  std::optional<SeparatrixGeometry> separatrices;  ///< geometry of the chosen edges
  std::optional<PatchLayout> patches;              ///< the mesh split along them, the patches
  std::vector<int> untraceableEdges;               ///< their graph edge ids
  size_t untraceableCandidates = 0;                ///< candidates forbidden: straight line meets a singularity/boundary
  std::map<std::string, size_t> untraceableBecause;
  int matchingResolves = 0;                        ///< re-solves after rejected separatrices
  bool conflictsRelaxed = false;                   ///< no conflict-free matching: fewest violated conflicts
  size_t violatedConflicts = 0;                    ///< conflicts the relaxed matching violates
  std::vector<int> portsLeftOpen;                  ///< no perfect matching: the graph ports left without a separatrix
  std::vector<int> portsSharedByCreases;           ///< graph ports two fixed edges start from (split for the matching)
  std::string failure;                             ///< set when no layout could be made (with why)
  std::string invalidBecause;                      ///< set when the layout made is not valid: why
  Stage completed = Stage::Read;
  /// Set when the run stopped because the next stage does not exist yet.
  std::string notImplemented;
  Timings timings;  ///< stage name, seconds
  StepSeconds layoutSteps;  ///< the layout stage's time: tracing, split + patches, UVs (all rounds)
  /// Optimal solves of this graph by (alpha, time limit), the latest few; `reusedSolve` is set when
  /// the last solveLayout took its result from there.
  std::map<std::pair<double, double>, SolvedLayout> solvedByAlpha;
  bool reusedSolve = false;
  /// The layout with the field's first guidance was not valid, so the other was tried (and kept).
  bool otherGuidanceTried = false;
  bool otherGuidanceKept = false;
  std::string otherGuidanceError;  ///< why the other guidance's run failed outright (empty: it did not)
  /// With field.dipoleRadius the layout was not valid, so the run with the pairs kept was tried (and kept).
  bool uncancelledTried = false;
  bool uncancelledKept = false;
  /// Still not valid, with singularities whose ports are wrong at vertices of creases the sharp
  /// angle marked: those creases were let go (features.letGo) and the run tried again (and kept).
  bool creasesLetGoTried = false;
  bool creasesLetGoKept = false;
  /// A run's layout was not valid and its map had flipped triangles outside the singularities'
  /// 1-rings: the run was tried again with those unfolded (unfoldAnywhere), and kept when better.
  bool unfoldTried = false;
  bool unfoldKept = false;
  /// field.dipoleRadius was set but no field was solved, so no pair could be cancelled: why.
  std::string pairsNotCancelledBecause;
  /// Set when the last solve's first matching proved that the graph has no conflict-free perfect
  /// matching (some port cannot be matched, or the conflicts make the linear relaxation
  /// infeasible): the matching's diagnosis. Empty otherwise.
  std::string matchingInfeasibleBecause;
  /// So the graph was grown again without the spiral stop (every isoline to Lmax) and solved; kept
  /// when its layout was better. `spiralStopMatching`: the diagnosis with the spiral stop.
  bool spiralStopLifted = false;
  bool spiralStopLiftedKept = false;
  std::string spiralStopMatching;
  /// Still none without the spiral stop: the graph was grown once more with isolines to twice Lmax
  /// and solved, kept when better. `lengthenedBecause`: the diagnosis before.
  bool isolinesLengthened = false;
  bool isolinesLengthenedKept = false;
  std::string lengthenedBecause;
  /// The remedies not started because kRemedyStartLimits x the time limit had passed since their
  /// run's start (by name, each once, from any of the runs), and that window in seconds.
  std::vector<std::string> remediesNotStarted;
  double remedyStartDeadlineS = 0;
};

/// Prepares the intake's surface for runLayout, in place: with options.splitFeatureEdges (and no
/// given parameterization, which is tied to the intake's triangles) the edges between feature
/// vertices are split, then the inner edges of regions between features that have too few vertices
/// for the index they must hold (refinement.h). The CLI and the Python module call it after intake.
void prepareSurface(SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options);

/// Runs the stages up to options.stopAfter. Throws NotImplementedError when a requested stage does
/// not exist yet, after recording what was done in `result` (so the caller can still write stats).
void runLayout(const SurfaceMesh& surface, const std::vector<int>& sharpEdges, const LayoutOptions& options,
               const Context& context, LayoutResult& result);

/// Re-runs the matching and the layout on the graph already in `result` (a new alpha, rho does not
/// apply): the interactive re-solve, without rebuilding the field, parameterization or graph.
void solveLayout(const SurfaceMesh& surface, const LayoutOptions& options, const Context& context,
                 LayoutResult& result);

/// The timings a run whose graph is grown again (from the same field and parameterization) starts
/// with: the entries before the first graph's, then every remedy's after it, without the first
/// graph's own layout-stage entries (the new graph's replace them). The total counts them all.
Timings timingsCarriedToRegrownGraph(const Timings& timings);

/// Stats JSON: {"input": ..., "field": ..., "timings_s": ..., "peak_memory_mb": ...}.
nlohmann::json layoutStats(const SurfaceMesh& surface, const LayoutResult& result);
nlohmann::json infoJson(const MeshInfo& info);
/// Peak resident memory of this process in MB.
double peakMemoryMb();

}  // namespace quadmatch
