#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sys/resource.h>
#include <unistd.h>
// quadmatch command line: `info` prints intake statistics, `layout` runs the pipeline.
// Exit codes: 0 success, 2 bad input (one line "error: ..." on stderr), 3 stage not implemented yet,
// 4 internal/solver failure or out of memory (also: an address-space limit below 512 MB); 1 when no
// layout was found (`solve`: the matching program is infeasible).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "quadmatch/debug_output.h"
#include "quadmatch/errors.h"
#include "quadmatch/geometry.h"
#include "quadmatch/given_parameterization.h"
#include "quadmatch/intake.h"
#include "quadmatch/library_checks.h"
#include "quadmatch/matching.h"
#include "quadmatch/pipeline.h"
#include "quadmatch/quad_mesh.h"
#include "quadmatch/shapes.h"

namespace qm = quadmatch;

/// A failed assertion inside a library: inside a guarded solver call (the matching's Clp and CBC
/// solves) that call is left and the run goes on without it; elsewhere the run ends as on any
/// internal error: one line on stderr, exit 4, not SIGABRT. Debian builds COIN-OR (Clp, CBC, CGL)
/// with its debug checks on, and one of them aborted the CLI on a fuzzed Elk
/// (ClpPrimalColumnSteepest.cpp:729; the pricing that failed it is no longer used). The executable's
/// definition takes the place of glibc's for every library it loads: the dynamic linker looks in the
/// executable first. (The Python module cannot; there glibc's abort() is caught inside the guarded calls.)
extern "C" [[noreturn]] void __assert_fail(const char* assertion, const char* file, unsigned int line,
                                           const char* /*function*/) noexcept {
  char check[768];
  std::snprintf(check, sizeof(check), "%s:%u: %s", file, line, assertion);
  qm::leaveGuardedCall(check);  // (returns only outside the guarded calls)
  char message[1024];
  const int length = std::snprintf(message, sizeof(message),
                                   "error: internal: a check inside a library failed (%s); please report "
                                   "it with the input file and options\n",
                                   check);
  if (length > 0) {
    if (size_t(length) >= sizeof(message)) message[sizeof(message) - 2] = '\n';  // (cut short: still one line)
    const ssize_t written = write(STDERR_FILENO, message, std::strlen(message));
    (void)written;
  }
  _exit(4);
}

namespace {

/// "3, 17, 40" (the first ten, then "..."): patch ids for the summary line.
std::string patchList(const std::vector<int>& patches) {
  std::string list;
  for (size_t k = 0; k < patches.size() && k < 10; ++k) list += (k ? ", " : "") + std::to_string(patches[k]);
  return patches.size() > 10 ? list + ", ..." : list;
}

void writeJson(const nlohmann::json& json, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw qm::InputError("cannot write '" + path + "'");
  out << json.dump(2) << "\n";
  qm::closeWritten(out, path);
}

void printInfo(const qm::MeshInfo& info, bool asJson) {
  if (asJson) {
    std::cout << qm::infoJson(info).dump(2) << "\n";
    return;
  }
  std::cout << "vertices:             " << info.vertices << "\n"
            << "faces:                " << info.faces << " (" << qm::faceTypeName(info.faceType) << ")\n"
            << "triangles:            " << info.triangles << "\n"
            << "edges:                " << info.edges << "\n"
            << "components:           " << info.components << "\n"
            << "boundary loops:       " << info.boundaryLoops << "\n"
            << "euler characteristic: " << info.eulerCharacteristic << "\n"
            << "genus:                " << info.genus << "\n"
            << "bbox diagonal:        " << info.bboxDiagonal << "\n";
  for (const auto& w : info.warnings) std::cout << "warning: " << w << "\n";
}

struct LayoutArgs {
  std::string mesh, output, stats, sharpEdgesFile, fieldIn, uvIn, stopAfter = "layout", fieldGuidance = "auto", fieldOut, uvOut, graphOut, separatricesOut, curvesOut, quadsOut;
  qm::QuadMeshOptions quadMesh;
};

/// The output files, before any work: none may be an input (`-o mesh.obj` on mesh.obj overwrote the
/// user's mesh) or another output (one overwrote the other), and the OBJ outputs may not be named as
/// another mesh format (an OBJ in a '.off' file).
void checkOutputFiles(const LayoutArgs& args) {
  namespace fs = std::filesystem;
  auto same = [](const std::string& a, const std::string& b) {
    std::error_code error;
    return fs::weakly_canonical(a, error) == fs::weakly_canonical(b, error);
  };
  const std::vector<std::pair<const char*, const std::string*>> inputs{
      {"the mesh", &args.mesh}, {"--sharp-edges", &args.sharpEdgesFile}, {"--field-in", &args.fieldIn}, {"--uv-in", &args.uvIn}};
  const std::vector<std::pair<const char*, const std::string*>> outputs{
      {"-o", &args.output}, {"--stats", &args.stats}, {"--field-out", &args.fieldOut}, {"--uv-out", &args.uvOut},
      {"--graph-out", &args.graphOut}, {"--separatrices-out", &args.separatricesOut}, {"--curves", &args.curvesOut},
      {"--quads", &args.quadsOut}};
  for (size_t i = 0; i < outputs.size(); ++i) {
    const auto& [name, path] = outputs[i];
    if (path->empty() || *path == "/dev/null") continue;
    for (const auto& [inputName, input] : inputs)
      if (!input->empty() && same(*path, *input))
        throw qm::InputError(std::string(name) + " '" + *path + "' is " + inputName +
                             " read: it would be overwritten; write the output elsewhere");
    for (size_t j = 0; j < i; ++j)
      if (!outputs[j].second->empty() && same(*path, *outputs[j].second))
        throw qm::InputError(std::string(outputs[j].first) + " and " + name + " name the same file '" + *path +
                             "': give each output its own");
    std::string extension = fs::path(*path).extension().string();
    for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
    const bool json = outputs[i].second == &args.stats || outputs[i].second == &args.graphOut;
    if (!json && (extension == ".off" || extension == ".ply" || extension == ".stl" || extension == ".json"))
      throw qm::InputError(std::string(name) + " writes OBJ: name the output '.obj', not '" + *path + "'");
  }
}

int runLayoutCommand(const LayoutArgs& args, qm::LayoutOptions options) {
  checkOutputFiles(args);
  if (!(args.quadMesh.quadSize > 0) || !std::isfinite(args.quadMesh.quadSize))
    throw qm::InputError("option quad-size must be a positive number of parametric units (1 = the layout's unit)");
  options.stopAfter = qm::parseStage(args.stopAfter);
  options.field.guidance = qm::parseFieldGuidance(args.fieldGuidance);
  options.validate();
  auto start = std::chrono::steady_clock::now();
  const qm::MeshArrays arrays = qm::readMeshFile(args.mesh);
  qm::SurfaceMesh surface = qm::intakeMesh(arrays);
  std::vector<int> sharp;
  if (!args.sharpEdgesFile.empty())
    sharp = qm::sharpEdgesToMeshEdges(surface, qm::readSharpEdgeFile(args.sharpEdgesFile));
  if (!args.fieldIn.empty()) options.givenField = qm::readDirectionFile(args.fieldIn);
  if (!args.uvIn.empty())
    options.givenUV = qm::cornerUVsOnHalfedges(surface, arrays, qm::readCornerUVs(args.uvIn, arrays));
  qm::prepareSurface(surface, sharp, options);
  qm::LayoutResult result;
  result.timings.emplace_back("read", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  int code = 0;
  std::string notImplemented;
  try {
    qm::runLayout(surface, sharp, options, qm::Context{}, result);
  } catch (const qm::NotImplementedError& e) {
    notImplemented = e.what();
    code = 3;
  }
  const auto writeStart = std::chrono::steady_clock::now();
  if (!args.fieldOut.empty() && result.field) qm::writeFieldObj(surface.mesh, *result.field, args.fieldOut);
  if (!args.graphOut.empty() && result.graph) writeJson(qm::graphToJson(result.graph->graph), args.graphOut);
  if (!args.separatricesOut.empty() && result.graph) qm::writeSeparatricesObj(*result.graph, args.separatricesOut);
  if (!args.curvesOut.empty() && result.separatrices) qm::writeCurvesObj(*result.separatrices, args.curvesOut);
  qm::OutputPolygons polygons;
  if (!args.output.empty() && result.patches) {
    const auto& layout = *result.patches;
    polygons = qm::computeOutputPolygons(arrays, surface, layout,
                                         qm::computeSourceCorners(surface.mesh, layout, surface.intakeTriangle));
    qm::writeLayoutObj(layout, args.output, &polygons);
  }
  std::optional<qm::QuadMesh> quadMesh;
  if (!args.quadsOut.empty() && result.patches && result.patches->valid) {
    quadMesh = qm::extractQuadMesh(*result.patches, args.quadMesh);
    qm::writeQuadMeshObj(*quadMesh, args.quadsOut);
  }
  if (!args.uvOut.empty() && result.parameterization)
    qm::writeParameterizationObj(surface.mesh, *result.parameterization, args.uvOut);
  nlohmann::json stats = qm::layoutStats(surface, result);
  if (!args.output.empty() && result.patches)
    stats["output"] = {{"faces", polygons.loopTotal.size()}, {"whole_input_polygons", polygons.wholeInputPolygons}};
  if (quadMesh) {
    stats["quad_mesh"] = qm::quadMeshStats(*quadMesh, args.quadMesh);
    stats["timings_s"]["quad_mesh"] = quadMesh->timeS;
  }
  // The output files' time, beside the pipeline's total (which ends before them).
  stats["timings_s"]["write"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - writeStart).count();
  if (!args.stats.empty()) writeJson(stats, args.stats);
  if (code == 3) {
    std::cerr << "error: " << notImplemented << " (completed: " << qm::stageName(result.completed)
              << "; use --stop-after " << qm::stageName(result.completed) << ")\n";
    return code;
  }
  std::cout << "completed stage: " << qm::stageName(result.completed) << "\n";
  for (const auto& w : surface.info.warnings) std::cout << "warning: " << w << "\n";  // as `info` prints them
  if (result.creasesLetGoKept && result.features)
    std::cout << "note: " << result.features->letGo
              << " edges above --sharp-angle were let go at crease corners the parameterization could not follow "
                 "(with them the layout was not valid)\n";
  if (!result.quadsNotFollowedBecause.empty())
    std::cout << "note: the quads were not followed: " << result.quadsNotFollowedBecause
              << " (--max-irregular 1 follows them)\n";
  if (!result.pairsNotCancelledBecause.empty())
    std::cout << "note: --dipole-radius had no effect: " << result.pairsNotCancelledBecause << "\n";
  if (stats.contains("field") && stats["field"].contains("jagged_rims") && stats["field"]["jagged_rims"].contains("note"))
    std::cout << "note: " << stats["field"]["jagged_rims"]["note"].get<std::string>() << "\n";
  if (result.parameterization)
    std::cout << "parameterization: " << result.parameterization->flippedTriangles << " flipped triangles ("
              << result.parameterization->flippedNearSingularities << " near singularities), "
              << (result.ports ? result.ports->ports.size() : 0) << " ports\n";
  if (result.graph)
    std::cout << "graph: " << result.graph->graph.edges.size() << " edges, " << result.graph->graph.conflicts.size()
              << " conflicts\n";
  if (result.matching)
    std::cout << "matching: " << qm::matchingStatusName(result.matching->status) << ", "
              << result.matching->chosen.size() << " separatrices, objective " << result.matching->objective << "\n";
  if (result.matching && !result.matching->failedLibraryCheck.empty())
    std::cout << "warning: " << result.matching->message << " (not proven optimal); please report it with the input "
              << "file and options\n";
  if (result.field)
    std::cout << "singularities: " << result.field->singularities.size()
              << " (index sum x4 = " << result.field->indexSum4 << ")\n";
  if (!result.failure.empty()) {
    std::cerr << "error: " << result.failure << "\n";
    return 1;
  }
  if (result.patches)
    std::cout << "layout: " << result.patches->patches << " patches, " << (result.patches->valid ? "valid" : "NOT valid")
              << " (" << result.patches->nonQuadPatches << " non-quad"
              << (result.patches->uvFlipped == 0
                      ? std::string()
                      : "; " + std::to_string(result.patches->uvFlipped) + " flipped UV triangles in patch" +
                            (result.patches->uvFlippedPatches.size() > 1 ? "es " : " ") +
                            patchList(result.patches->uvFlippedPatches))
              << ")"
              << (result.invalidBecause.empty() ? "" : ": " + result.invalidBecause) << "\n";
  if (quadMesh)
    std::cout << "quad mesh: " << quadMesh->quads.size() << " quads, " << quadMesh->points.size() << " vertices, "
              << quadMesh->irregularVertices << " irregular\n";
  if (!quadMesh && !args.quadsOut.empty())
    std::cout << "warning: no quad mesh written to '" << args.quadsOut << "': "
              << (result.patches ? "the layout is not valid" : "no layout") << "\n";
  if (quadMesh && quadMesh->nonManifoldEdges > 0)
    std::cout << "warning: the quad mesh is not manifold at " << quadMesh->nonManifoldEdges
              << " edges (where two layout curves between the same two corners are one quad wide, they become one "
                 "edge): choose a smaller --quad-size\n";
  if (quadMesh && quadMesh->degenerateQuads > 0)
    std::cout << "warning: the quad mesh leaves out " << quadMesh->degenerateQuads
              << " quads whose corners fold onto each other (where a patch meets itself round a corner of the "
                 "layout): it has holes there\n";
  return code;
}

/// The process environment this machine wants, set before the libraries start (they read it only
/// then), so the CLI re-executes itself once with it. Nothing the user set is overridden, and
/// nothing changes if the exec fails.
/// - The solver stages touch hundreds of MB of fresh memory, and on virtual machines (this one) a
///   page fault is expensive: glibc backs its heap with transparent huge pages (glibc.malloc.hugetlb),
///   takes every block from that heap instead of mapping large ones on their own (mmap_max=0) and
///   keeps freed memory for reuse instead of returning it to the kernel (trim_threshold), so the
///   factors and matrices of one stage reuse the pages of the last: 110k -> 2.4k page faults and
///   0.6 -> 0.06 s of kernel time at 100k triangles.
/// - OpenBLAS's idle worker threads spin on sched_yield between the small dense blocks of a sparse
///   factorization: one BLAS thread is as fast here and leaves the other core free.
void tuneProcessEnvironment(char** argv) {
  if (std::getenv("QUADMATCH_TUNED")) return;
  if (setenv("QUADMATCH_TUNED", "1", 1) != 0) return;
  const char* current = std::getenv("GLIBC_TUNABLES");
  std::string tunables = current ? current : "";
  for (const char* tunable : {"glibc.malloc.hugetlb=1", "glibc.malloc.top_pad=67108864",
                              "glibc.malloc.mmap_max=0", "glibc.malloc.trim_threshold=4294967296"}) {
    const std::string name(tunable, std::strchr(tunable, '=') + 1);
    if (tunables.find(name) != std::string::npos) continue;
    tunables += std::string(tunables.empty() ? "" : ":") + tunable;
  }
  if (setenv("GLIBC_TUNABLES", tunables.c_str(), 1) != 0) return;
  setenv("OPENBLAS_NUM_THREADS", "1", 0);
  execv("/proc/self/exe", argv);
}

/// Under an address-space limit (ulimit -v) too small for the solvers' buffers, why not ("" when it is
/// large enough or there is none). At 250 MB even an icosahedron hung inside OpenBLAS, which retries a
/// failed buffer allocation forever; 300 MB ran it. The floor leaves room above that.
std::string addressSpaceTooSmall() {
  constexpr rlim_t kFloorMB = 512;
  rlimit limit{};
  if (getrlimit(RLIMIT_AS, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY || limit.rlim_cur >= (kFloorMB << 20))
    return "";
  return "the address-space limit (ulimit -v) is " + std::to_string(limit.rlim_cur >> 20) + " MB, below the " +
         std::to_string(kFloorMB) +
         " MB a layout needs at the least (the linear algebra reserves a 128 MB buffer): raise it (ulimit -v "
         "unlimited, or 4194304 for 4 GB)";
}
}  // namespace

int main(int argc, char** argv) {
  tuneProcessEnvironment(argv);
  CLI::App app{"QuadMatch: perfect-matching quad layouts for manifold meshes"};
  app.require_subcommand(1);

  std::string infoMesh;
  bool infoAsJson = false;
  auto* info = app.add_subcommand("info", "print intake statistics of a mesh");
  info->add_option("mesh", infoMesh, "OBJ, OFF, PLY or STL file")->required();
  info->add_flag("--json", infoAsJson, "print JSON");

  LayoutArgs args;
  qm::LayoutOptions options;
  auto* layout = app.add_subcommand("layout", "compute a quad patch layout");
  layout->add_option("mesh", args.mesh, "OBJ, OFF, PLY or STL file")->required();
  layout->add_option("-o,--output", args.output, "split mesh with per-patch UVs (OBJ)");
  layout->add_option("--stats", args.stats, "write the stats JSON here");
  layout->add_option("--alpha", options.alpha, "weight of triangle height vs base (paper eq. 1)")->capture_default_str();
  layout->add_option("--rho", options.rho, "spiral stop ratio")->capture_default_str();
  layout->add_flag("!--keep-spiral-stop", options.liftSpiralStop,
                   "when the graph has no conflict-free perfect matching, do not grow it again without the spiral stop");
  layout->add_option("--sizing", options.sizing, "parametric unit as a fraction of the bounding diagonal")
      ->capture_default_str();
  layout->add_option("--lmax-factor", options.lmaxFactor, "Lmax = factor x diagonal / h")->capture_default_str();
  layout->add_option("--sharp-angle", options.features.sharpAngleDeg, "mark edges above this dihedral angle (deg)")
      ->capture_default_str();
  layout->add_option("--sharp-edges", args.sharpEdgesFile, "file of sharp edges: two vertex indices per line");
  layout->add_option("--field-in", args.fieldIn, "given cross field: one 3D direction per input face per line");
  layout->add_option("--uv-in", args.uvIn,
                     "given periodic parameterization: an OBJ with the mesh's faces and a vt per corner (e.g. --uv-out's)");
  layout->add_option("--field-guidance", args.fieldGuidance,
                     "field aligns to: auto (the smoothed copy's field when the surface's curvature disagrees with "
                     "it, e.g. a scan; on an invalid layout the other is tried), surface, smoothed")
      ->capture_default_str();
  layout->add_option("--field-smoothing", options.field.smoothingScale,
                     "field: follow the surface smoothed over this fraction of the bounding diagonal (0 = off)")
      ->capture_default_str();
  layout->add_option("--curvature-alignment", options.field.curvatureAlignment, "field: curvature vs smoothness")
      ->capture_default_str();
  layout->add_option("--smoothed-alignment", options.field.smoothedAlignment,
                     "field: weight of the smoothed copy's field vs smoothness, where the field follows the copy")
      ->capture_default_str();
  layout->add_option("--spike-defect", options.field.spikeDefectDegrees,
                     "field: where it follows the smoothed copy, inner vertices whose angle defect is beyond this "
                     "(degrees) have the excess spread over the smoothing scale for the smoothness energy")
      ->capture_default_str();
  layout->add_option("--dipole-radius", options.field.dipoleRadius,
                     "field: cancel pairs of opposite singularities closer than this fraction of the bounding diagonal "
                     "(0 = keep them)")
      ->capture_default_str();
  layout->add_flag("!--no-quad-structure", options.useQuadStructure,
                   "pure quad input: solve field and parameterization on the triangulation instead of using the quads");
  layout->add_option("--max-irregular", options.maxIrregularFraction,
                     "pure quad input: use the quads only where at most this fraction of the vertices is irregular "
                     "(beyond it, e.g. a voxel remesh's quads, the cross field lays it out; 1 = always use them)")
      ->capture_default_str();
  layout->add_flag("!--no-feature-split", options.splitFeatureEdges,
                   "keep the triangles as they are: by default edges between two sharp or boundary vertices are "
                   "split at their midpoints (so that no triangle has to collapse onto a straight crease), and so "
                   "are the inner edges of a region between creases with too few vertices for its singularities");
  layout->add_option("--stop-after", args.stopAfter, "read|field|parameterization|graph|matching|layout")
      ->capture_default_str();
  layout->add_option("--time-limit", options.timeLimit,
                     "seconds for the matching solve; a layout that is not valid is tried again in other ways (the "
                     "remedies) only within twice this of its run's start")->capture_default_str();
  layout->add_option("--mip-gap", options.mipGap,
                     "after 5 s the matching stops at a solution within this relative gap of its lower bound "
                     "(0 = search to the proven optimum or the time limit)")
      ->capture_default_str();
  layout->add_option("--field-out", args.fieldOut, "write the cross field as OBJ line segments");
  layout->add_option("--uv-out", args.uvOut, "write the mesh with the parameterization as vt (OBJ)");
  layout->add_option("--graph-out", args.graphOut, "write the graph G with its conflicts (quadmatch-graph-1 JSON)");
  layout->add_option("--separatrices-out", args.separatricesOut, "write the open separatrices as OBJ polylines");
  layout->add_option("--curves", args.curvesOut, "write the layout curves (chosen separatrices) as OBJ polylines");
  layout->add_option("--quads", args.quadsOut,
                     "write a quad mesh of the layout (OBJ): each patch a grid of quads, conforming across patches");
  layout->add_option("--quad-size", args.quadMesh.quadSize,
                     "quad edge length for --quads in parametric units (--sizing x diagonal; 2 = about a quarter of "
                     "the quads)")->capture_default_str();

  std::string graphPath, solveStats;
  qm::MatchingOptions matchingOptions;
  auto* solve = app.add_subcommand("solve", "solve a graph dump (quadmatch-graph-1 JSON) standalone");
  solve->add_option("graph", graphPath, "graph JSON (layout --graph-out)")->required();
  solve->add_option("--alpha", matchingOptions.alpha, "weight of triangle height vs base")->capture_default_str();
  solve->add_option("--time-limit", matchingOptions.timeLimit, "seconds")->capture_default_str();
  solve->add_option("--mip-gap", matchingOptions.nearOptimalGap,
                    "after 5 s stop at a solution within this relative gap of the lower bound (0 = to the proof)")
      ->capture_default_str();
  solve->add_option("--stats", solveStats, "write {\"matching\": ...} JSON here");

  std::string shapeName, shapeOut, shapeSharpOut;
  qm::ShapeOptions shapeOptions;
  auto* generate = app.add_subcommand("generate", "write an analytic mesh (square, lshape, cube, frame, sphere, torus)");
  generate->add_option("shape", shapeName, "shape name")->required();
  generate->add_option("-o,--output", shapeOut, "OBJ file")->required();
  generate->add_option("--sharp-out", shapeSharpOut, "write its crease edges (for --sharp-edges)");
  generate->add_option("--resolution", shapeOptions.resolution, "cells per unit")->capture_default_str();
  generate->add_flag("--quads", shapeOptions.quads, "keep quads");
  generate->add_option("--jitter", shapeOptions.jitter, "move interior vertices (flat shapes)");
  generate->add_flag("--random-diagonals", shapeOptions.randomDiagonals, "random quad diagonals");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "error: " << e.what() << " (see --help)\n";
    return 2;
  }

  try {
    if (*info) {
      printInfo(qm::intakeMesh(qm::readMeshFile(infoMesh)).info, infoAsJson);
      return 0;
    }
    if (*solve) {
      if (!(matchingOptions.alpha >= 0)) throw qm::InputError("option alpha must be >= 0");
      if (!(matchingOptions.nearOptimalGap >= 0) || matchingOptions.nearOptimalGap >= 1)
        throw qm::InputError("option mip-gap is a relative gap and must be in [0, 1)");
      const qm::MatchingGraph graph = qm::readGraphFile(graphPath);
      const qm::MatchingResult result = qm::solveMatching(graph, matchingOptions, qm::Context{});
      const nlohmann::json stats = {{"matching", qm::matchingStats(result)},
                                    {"timings_s", {{"matching", result.timeS}, {"total", result.timeS}}},
                                    {"peak_memory_mb", qm::peakMemoryMb()}};
      if (!solveStats.empty()) writeJson(stats, solveStats);
      std::cout << stats["matching"].dump(2) << "\n";
      if (!result.chosen.empty()) {
        const std::string problem = qm::checkMatching(graph, result.chosen);
        if (!problem.empty()) throw std::runtime_error("solver returned an invalid matching: " + problem);
      }
      return result.status == qm::MatchingStatus::Infeasible ? 1 : 0;
    }
    if (*generate) {
      std::string extension = std::filesystem::path(shapeOut).extension().string();
      std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
      if (extension != ".obj")  // (an .off name used to get OBJ text that no reader takes as OFF)
        throw qm::InputError("generate writes OBJ: name the output '.obj', not '" + shapeOut + "'");
      qm::writeShape(qm::makeShape(shapeName, shapeOptions), shapeOut, shapeSharpOut);
      return 0;
    }
    if (const std::string why = addressSpaceTooSmall(); !why.empty()) {
      std::cerr << "error: " << why << "\n";
      return 4;
    }
    qm::reserveSolverWorkspace();
    return runLayoutCommand(args, options);
  } catch (const qm::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::bad_alloc&) {
    std::cerr << "error: out of memory\n";
    return 4;
  } catch (const std::exception& e) {
    std::cerr << "error: internal: " << e.what() << "\n";
    return 4;
  }
}
