#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>

#include "quadmatch/given_parameterization.h"
#include "quadmatch/intake.h"
#include "quadmatch/parameterization.h"
#include "quadmatch/pipeline.h"
#include "quadmatch/ports.h"
#include "quadmatch/shapes.h"
#include "test_helpers.h"

using namespace quadmatch;

namespace {

struct StageRun {
  SurfaceMesh surface;
  Features features;
  FaceFrames frames;
  CrossField field;
  Parameterization param;
  PortSet ports;
};

StageRun run(const MeshArrays& arrays, const std::vector<VertexPair>& sharp = {}) {
  StageRun r;
  r.surface = intakeMesh(arrays);
  r.features = detectFeatures(r.surface.mesh, sharpEdgesToMeshEdges(r.surface, sharp), {});
  r.frames = computeFaceFrames(r.surface.mesh);
  r.field = computeCrossField(r.surface.mesh, r.frames, r.features, {}, Context{});
  r.param = computeParameterization(r.surface.mesh, r.frames, r.features, r.field, {}, Context{});
  r.ports = computePorts(r.surface.mesh, r.field, r.param);
  return r;
}


/// Every interior edge: the corner uvs of one side map exactly onto the other side's.
void expectExactTransitions(const StageRun& r, const std::string& name) {
  const auto& mesh = r.surface.mesh;
  size_t bad = 0;
  for (auto e : mesh.edges()) {
    if (e.is_boundary()) continue;
    const auto h = e.h0(), o = e.h1();
    const Transition& t = r.param.transition[h.idx()];
    EXPECT_EQ(r.param.transition[o.idx()], t.inverse());
    if (!(t.apply(r.param.cornerUV[h.idx()]) == r.param.cornerUV[o.prev().idx()])) ++bad;
    if (!(t.apply(r.param.cornerUV[h.prev().idx()]) == r.param.cornerUV[o.idx()])) ++bad;
    if (!r.param.isCutEdge[e.idx()]) EXPECT_EQ(t, Transition{}) << name;
  }
  EXPECT_EQ(bad, 0u) << name;
  EXPECT_EQ(r.param.nonExactConstraints, 0u) << name;
}

/// Around every interior vertex the transitions compose to a rotation by its index about its uv.
void expectHolonomy(const StageRun& r, const std::string& name) {
  const auto& mesh = r.surface.mesh;
  for (auto v : mesh.vertices()) {
    if (v.is_boundary()) continue;
    const auto start = v.halfedge().opp();  // incoming
    Transition total;
    auto h = start;
    do {
      total = r.param.transition[h.idx()].compose(total);
      h = h.opp().prev();
    } while (h != start);
    const int index4 = r.field.index4[v.idx()];
    EXPECT_EQ(total.rotation, ((index4 % 4) + 4) % 4) << name << " vertex " << v.idx();
    EXPECT_EQ(total.apply(r.param.cornerUV[start.idx()]), r.param.cornerUV[start.idx()])
        << name << ": vertex " << v.idx() << " is not a fixed point of its holonomy";
  }
}

/// Ports: count equals the valence, and the uv angle sum equals valence x 90 degrees.
void expectPorts(const StageRun& r, const std::string& name) {
  const auto& mesh = r.surface.mesh;
  EXPECT_EQ(r.ports.countMismatches, 0u) << name;
  for (size_t s = 0; s + 1 < r.ports.firstPort.size(); ++s) {
    const int v = r.ports.singularVertices[s];
    const int count = r.ports.firstPort[s + 1] - r.ports.firstPort[s];
    const int expected = r.ports.forcedVertex == v ? 4 : (mesh.is_boundary(OpenMesh::VertexHandle(v)) ? 3 : 4) - r.field.index4[v];
    EXPECT_EQ(count, expected) << name << " vertex " << v;
    double angle = 0;
    for (auto h : mesh.vih_range(OpenMesh::VertexHandle(v))) {
      if (mesh.is_boundary(h)) continue;
      const GridUV& p = r.param.cornerUV[h.idx()];
      const GridUV& a = r.param.cornerUV[mesh.next_halfedge_handle(h).idx()];
      const GridUV& b = r.param.cornerUV[mesh.prev_halfedge_handle(h).idx()];
      const double ax = double(a[0] - p[0]), ay = double(a[1] - p[1]), bx = double(b[0] - p[0]), by = double(b[1] - p[1]);
      angle += std::atan2(ax * by - ay * bx, ax * bx + ay * by);
    }
    const double quarterTurns = mesh.is_boundary(OpenMesh::VertexHandle(v)) ? count - 1 : count;
    EXPECT_NEAR(angle, quarterTurns * M_PI / 2, 1e-6) << name << " vertex " << v;
  }
}

}  // namespace

TEST(ParameterizationSuite, AnalyticMeshesAreExact) {
  const std::vector<std::pair<std::string, Shape>> shapes = {
      {"cube", makeCube(res(4))},          {"cube-random", makeCube(res(5, true))},
      {"sphere", makeSphere(res(6))},      {"torus", makeTorus(2.0, 0.7, res(8))},
      {"frame", makeFrame(res(3))},        {"square", makeSquare(res(6, false, 0.3))},
      {"lshape", makeLShape(res(4, true))}};
  for (const auto& [name, shape] : shapes) {
    for (bool sharp : {true, false}) {
      StageRun r = run(shape.arrays, sharp ? shape.sharpEdges : std::vector<VertexPair>{});
      expectExactTransitions(r, name);
      expectHolonomy(r, name);
      expectPorts(r, name);
      EXPECT_EQ(r.param.isolineConstraintError, 0.0) << name;
      EXPECT_EQ(r.param.flippedNearSingularities, 0u) << name;
      EXPECT_EQ(r.param.windingDefects, 0u) << name;
    }
  }
}

/// A 4 x 4 cube with 4 triangles deleted (3 boundary loops; fuzz seed 14), whose field turns by
/// exactly 45 degrees across dozens of edges: the combing's jumps break each tie as the vertex
/// indices do, so the transitions are exact and compose round each vertex to its index. (Rounding the
/// whole angle gave tree edges jumps; the rotation then changed along a cut arc: an internal error.)
TEST(ParameterizationSuite, FieldTiesAtFortyFiveDegreesAreCombedAsTheIndicesCountThem) {
  StageRun r = run(readMeshFile(testData("cube_three_holes_ties.obj")));
  const auto& mesh = r.surface.mesh;
  size_t ties = 0;
  for (auto e : mesh.edges())
    if (!e.is_boundary() && std::abs(std::abs(fieldTurnAcross(mesh, r.frames, r.field.power, e.h0())) - M_PI) < 1e-9)
      ++ties;
  EXPECT_GE(ties, 10u) << "the mesh no longer has the ties this test is about";
  expectExactTransitions(r, "cube with holes");
  expectHolonomy(r, "cube with holes");
  expectPorts(r, "cube with holes");
}

/// A parameterization given as input: our own (sphere, torus, cube with sharp edges, L-shape), fed
/// back as per-corner uv, is validated, gives the same cones, and is reproduced with exact
/// transitions; a uv map turned by 30 degrees in one face is rejected with a specific error.
TEST(ParameterizationSuite, GivenParameterizationIsReproducedAndValidated) {
  const std::vector<std::pair<std::string, Shape>> shapes = {{"sphere", makeSphere(res(6))},
                                                             {"torus", makeTorus(2.0, 0.7, res(8))},
                                                             {"cube", makeCube(res(4))},
                                                             {"lshape", makeLShape(res(4, true))}};
  for (const auto& [name, shape] : shapes) {
    const StageRun r = run(shape.arrays, shape.sharpEdges);
    const TriMesh& mesh = r.surface.mesh;
    std::vector<CornerUV> uv(mesh.n_halfedges(), CornerUV{0, 0});
    for (auto h : mesh.halfedges())
      if (!h.is_boundary())
        uv[h.idx()] = {0.37 * r.param.toUnits(r.param.cornerUV[h.idx()][0]),
                       0.37 * r.param.toUnits(r.param.cornerUV[h.idx()][1])};  // another unit
    GivenParameterization given = analyzeGivenUV(r.surface, r.frames, uv);
    EXPECT_EQ(given.index4, r.field.index4) << name;
    EXPECT_LT(given.maxTransitionResidual, 1e-9) << name;
    EXPECT_NEAR(given.unit, r.param.h / 0.37, 0.1 * r.param.h / 0.37) << name;  // a mean: the map is not isometric
    CrossField field = computeCrossField(mesh, r.frames, r.features, {}, Context{}, &given.power);
    setIndices(mesh, given.index4, field);
    ParameterizationOptions options;
    options.givenGradients = given.gradients;
    options.givenRotation = given.rotation;
    options.givenUnit = given.unit;
    const Parameterization p = computeParameterization(mesh, r.frames, r.features, field, options, Context{});
    EXPECT_TRUE(p.given) << name;
    EXPECT_LT(p.givenDeviation, 1e-6) << name;
    EXPECT_EQ(p.maxTransitionError, 0.0) << name;
    EXPECT_EQ(p.nonExactConstraints, 0u) << name;
    EXPECT_EQ(p.flippedTriangles, r.param.flippedTriangles) << name;
    const PortSet ports = computePorts(mesh, field, p);
    EXPECT_EQ(ports.ports.size(), r.ports.ports.size()) << name;
    EXPECT_EQ(ports.countMismatches, 0u) << name;

    // Not periodic: one face's uv turned by 30 degrees about its first corner.
    std::vector<CornerUV> turned = uv;
    const auto f = *mesh.faces().begin();
    const CornerUV centre = uv[f.halfedge().idx()];
    for (auto h : f.halfedges()) {
      const double x = uv[h.idx()][0] - centre[0], y = uv[h.idx()][1] - centre[1];
      const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
      turned[h.idx()] = {centre[0] + c * x - s * y, centre[1] + s * x + c * y};
    }
    try {
      analyzeGivenUV(r.surface, r.frames, turned);
      ADD_FAILURE() << name << ": a uv turned by 30 degrees in one face was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("not a periodic parameterization"), std::string::npos) << e.what();
    }
  }
}

TEST(ParameterizationSuite, FlatSquareIsThePlanarCoordinatesOverH) {
  for (double jitter : {0.0, 0.3}) {
    Shape square = makeSquare(res(7, true, jitter));
    StageRun r = run(square.arrays);
    EXPECT_EQ(r.param.cutEdges, 0u);
    const auto& mesh = r.surface.mesh;
    // uv = R^k (x, y) / h + t for one quarter turn k and translation t.
    const auto h0 = *mesh.halfedges().begin();
    const auto ref = h0.is_boundary() ? h0.opp() : h0;
    const Vec3 p0 = mesh.point(ref.to());
    double worst = 0;
    for (int k = 0; k < 4; ++k) {
      double err = 0;
      for (auto h : mesh.halfedges()) {
        if (h.is_boundary()) continue;
        const Vec3 d = (mesh.point(h.to()) - p0) / r.param.h;
        const GridUV rot = rotateQuarter({std::llround(d[0] * 1e6), std::llround(d[1] * 1e6)}, k);
        for (int c = 0; c < 2; ++c) {
          const double uv = r.param.toUnits(r.param.cornerUV[h.idx()][c] - r.param.cornerUV[ref.idx()][c]);
          err = std::max(err, std::abs(uv - rot[c] * 1e-6));
        }
      }
      worst = k == 0 ? err : std::min(worst, err);
    }
    EXPECT_LT(worst, 1e-5) << "jitter " << jitter;
    EXPECT_EQ(r.param.flippedTriangles, 0u);
  }
}

TEST(ParameterizationSuite, CubeEdgesAreIsolinesAndCornersHaveThreePorts) {
  Shape cube = makeCube(res(5, true));
  StageRun r = run(cube.arrays, cube.sharpEdges);
  EXPECT_EQ(r.param.flippedTriangles, 0u);
  ASSERT_EQ(r.ports.singularVertices.size(), 8u);
  EXPECT_EQ(r.ports.ports.size(), 24u);
  // Every sharp edge keeps one coordinate exactly constant.
  const auto& mesh = r.surface.mesh;
  for (auto e : mesh.edges()) {
    if (!r.features.isSharpEdge[e.idx()]) continue;
    const int c = r.param.isolineCoordinate[e.idx()];
    ASSERT_GE(c, 0);
    EXPECT_EQ(r.param.cornerUV[e.h0().idx()][c], r.param.cornerUV[e.h0().prev().idx()][c]);
    // Across a cut with an odd rotation the other coordinate is the constant one.
    const int c1 = r.param.transition[e.h0().idx()].rotation % 2 ? 1 - c : c;
    EXPECT_EQ(r.param.cornerUV[e.h1().idx()][c1], r.param.cornerUV[e.h1().prev().idx()][c1]);
  }
  // Each cube edge has length 1 world unit = 1/sizing/diag units.
  const double expected = 1.0 / r.param.h;
  for (auto e : mesh.edges()) {
    if (!r.features.isSharpEdge[e.idx()]) continue;
    const auto h = e.h0();
    const int c = 1 - r.param.isolineCoordinate[e.idx()];
    const double len = std::abs(r.param.toUnits(r.param.cornerUV[h.idx()][c] - r.param.cornerUV[h.prev().idx()][c]));
    EXPECT_NEAR(len, expected / 5.0, 1e-6);  // 5 grid edges per cube edge
  }
}

TEST(ParameterizationSuite, PortsOfSquareLShapeAndValenceFive) {
  StageRun square = run(makeSquare(res(4)).arrays);
  ASSERT_EQ(square.ports.singularVertices.size(), 4u);
  for (const Port& p : square.ports.ports) EXPECT_EQ(p.kind, PortKind::BoundaryTangent);
  EXPECT_EQ(square.ports.ports.size(), 8u);

  StageRun lshape = run(makeLShape(res(3)).arrays);
  int inward = 0;
  for (const Port& p : lshape.ports.ports) inward += p.kind == PortKind::BoundaryInward;
  EXPECT_EQ(inward, 2);  // the concave corner: 2 tangent + 2 inward

  Shape frame = makeFrame(res(3));
  StageRun r = run(frame.arrays, frame.sharpEdges);
  int fives = 0;
  for (size_t s = 0; s + 1 < r.ports.firstPort.size(); ++s) {
    const int count = r.ports.firstPort[s + 1] - r.ports.firstPort[s];
    if (count != 5) continue;
    ++fives;
    // CCW order: consecutive ports are consecutive quarter turns in the unrolled star.
    for (int k = r.ports.firstPort[s]; k < r.ports.firstPort[s + 1]; ++k) EXPECT_EQ(r.ports.ports[k].order, k - r.ports.firstPort[s]);
  }
  EXPECT_EQ(fives, 8);  // the inner corners of the hole
}

TEST(ParameterizationSuite, ForcedVertexOnTheTorus) {
  StageRun r = run(makeTorus(2.0, 0.7, res(8)).arrays);
  EXPECT_TRUE(r.field.singularities.empty());
  EXPECT_GE(r.ports.forcedVertex, 0);
  EXPECT_EQ(r.ports.ports.size(), 4u);
  EXPECT_EQ(r.param.flippedTriangles, 0u);
}

TEST(ParameterizationSuite, SharedMeshesWhenPresent) {
  // Organic and CAD meshes, closed and with boundary: no triangle next to a singularity is flipped
  // (the local stiffening rounds and the ring repair; the issue notes list the meshes with flips
  // left, e.g. the ABC CAD meshes with needle triangles).
  for (const char* name : {"fertility.off", "bunny.off", "rockerarm_2500.obj", "fandisk_7k.off", "elk.off",
                           "cup.off", "joint_coarse.off", "halftunnel_quad.off", "botijo_quad_miq.obj", "blade.off",
                           "kitten.off", "spot.obj", "hand.off", "bumpy_sphere.off", "rockerarm_1250.off",
                           "anchor.off", "pinion.off", "couplingdown.off", "thingi_1146164.off",
                           // 1-ring flips the ring repair (fans solved over a few rings) removed:
                           "elephant.obj", "casting.off", "bimba.obj"}) {
    const std::string path = sharedMesh(name);
    if (path.empty()) GTEST_SKIP() << "../shared/meshes not present";
    MeshArrays arrays = readMeshFile(path);
    StageRun r = run(arrays);
    expectExactTransitions(r, name);
    expectHolonomy(r, name);
    EXPECT_EQ(r.param.isolineConstraintError, 0.0) << name;
    EXPECT_EQ(r.param.flippedNearSingularities, 0u) << name;
    EXPECT_EQ(r.ports.countMismatches, 0u) << name;
  }
  // Flips two rings out, none in a singularity's 1-ring. From ABC 3 on they had 1-ring flips the fans
  // could not remove (needles, singularities next to each other) and the positivity pass did; ABC 5,
  // 6, 8 and 9 had index +1 vertices in their fields (cone angle 0: no positive map exists), which
  // the field now splits.
  for (const char* name : {"sharp_sphere.off", "cheese_genus133.off", "abc_00000003.off", "abc_00000007.off",
                           "chassis_upright.off", "block.off", "bob_tri.obj", "turbine.off",
                           "sword_quad_dominant.obj", "abc_00000005.off", "abc_00000006.off", "abc_00000008.off",
                           "abc_00000009.off"}) {
    const std::string path = sharedMesh(name);
    if (path.empty()) GTEST_SKIP() << "../shared/meshes not present";
    MeshArrays arrays = readMeshFile(path);
    StageRun r = run(arrays);
    expectExactTransitions(r, name);
    EXPECT_EQ(r.param.flippedAtSingularities, 0u) << name;
    if (std::string(name) == "bob_tri.obj" || std::string(name) == "turbine.off")
      EXPECT_GT(r.param.positivityPasses, 0u) << name;  // the fans alone left them flipped
  }
}

// The requirement, over every closed mesh in ../shared/meshes that intake accepts (pure quad
// meshes are laid out from their own exact unit-square charts, so the triangle or mixed ones are the
// ones solved here): no flipped triangle in a singularity's 1-ring. The flips elsewhere are summed.
TEST(ParameterizationSuite, NoFlippedOneRingOnAnyClosedSharedMesh) {
  const std::string folder = std::string(QUADMATCH_SHARED_MESHES);
  if (!std::filesystem::exists(folder)) GTEST_SKIP() << "../shared/meshes not present";
  std::vector<std::string> paths;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".off" || ext == ".obj") paths.push_back(entry.path().string());
  }
  std::sort(paths.begin(), paths.end());
  size_t solved = 0, flippedElsewhere = 0, windingDefects = 0;
  for (const std::string& path : paths) {
    MeshArrays arrays;
    SurfaceMesh surface;
    try {
      arrays = readMeshFile(path);
      surface = intakeMesh(arrays);
    } catch (const InputError&) {
      continue;  // refused with its message (non-manifold Buddha, Beetle coarse): not a closed manifold mesh
    }
    if (surface.info.boundaryEdges > 0 || surface.info.faceType == FaceType::Quad) continue;
    StageRun r = run(arrays);
    EXPECT_EQ(r.param.flippedAtSingularities, 0u) << path;
    // A 1-ring that wraps a full turn short of its cone (no flip shows it) has 4 ports too few or too
    // many: each such vertex is one the port count flags (ABC 3: 2 of them).
    EXPECT_LE(r.param.windingDefects, r.ports.countMismatches) << path;
    windingDefects += r.param.windingDefects;
    flippedElsewhere += r.param.flippedTriangles;
    ++solved;
  }
  EXPECT_GE(solved, 40u);  // the shared set has 50 or so
  std::cout << solved << " closed triangle/mixed meshes, " << flippedElsewhere
            << " flipped triangles away from singularities in all, " << windingDefects << " winding defects\n";
}

// The local solves read their systems from the energy kept since the global solve, each row brought
// up to its faces' current stiffness: every system equals the one its region's faces give assembled
// anew. Meshes whose local rounds stiffen faces with corners that depend on several unknowns: a
// tetrahedron with its edges above 30 degrees sharp, left whole (as --no-feature-split leaves it;
// prepared as runLayout does, its faces are facets split into 3 quads each, and nothing folds),
// and CAD parts of ../shared when present.
TEST(ParameterizationSuite, LocalSolvesReadTheSystemsTheirFacesGive) {
  auto check = [](MeshArrays arrays, const std::string& name, bool split = true) {
    LayoutOptions layout;
    layout.features.sharpAngleDeg = 30;
    layout.splitFeatureEdges = split;
    SurfaceMesh surface = intakeMesh(arrays);
    prepareSurface(surface, {}, layout);
    const Features features = detectFeatures(surface.mesh, {}, layout.features);
    const FaceFrames frames = computeFaceFrames(surface.mesh);
    const CrossField field = computeCrossField(surface.mesh, frames, features, {}, Context{});
    ParameterizationOptions options;
    options.checkLocalSystems = true;
    const Parameterization param = computeParameterization(surface.mesh, frames, features, field, options, Context{});
    EXPECT_GT(param.localSolves, 0u) << name;
    EXPECT_GT(param.stiffeningRounds, 0) << name;
    EXPECT_LT(param.localSystemMismatch, 1e-9) << name;
    // Without the check the same map: the check only reads.
    const Parameterization plain = computeParameterization(surface.mesh, frames, features, field, {}, Context{});
    EXPECT_EQ(plain.cornerUV, param.cornerUV) << name;
    return param.localSystemMismatch;
  };
  check(readMeshFile(testData("tetra.off")), "tetra", false);
  for (const char* name : {"fandisk_7k.off", "abc_00000007.off", "joint_coarse.off"}) {
    const std::string path = sharedMesh(name);
    if (path.empty()) GTEST_SKIP() << "../shared/meshes not present";
    std::cout << name << ": largest relative difference " << check(readMeshFile(path), name) << "\n";
  }
}

namespace {

/// The parameterization as runLayout prepares and solves it, with the edges above `sharpAngle`.
Parameterization parameterizationWithCreases(const MeshArrays& arrays, double sharpAngle,
                                            FieldGuidance guidance = FieldGuidance::Auto, bool unfoldAnywhere = false) {
  LayoutOptions options;
  options.features.sharpAngleDeg = sharpAngle;
  options.field.guidance = guidance;
  options.unfoldAnywhere = unfoldAnywhere;
  options.stopAfter = Stage::Parameterization;
  SurfaceMesh surface = intakeMesh(arrays);
  prepareSurface(surface, {}, options);
  LayoutResult result;
  runLayout(surface, {}, options, Context{}, result);
  return *result.parameterization;
}

/// Its crease and closure rows all kept exactly, and the transitions exact.
void expectExact(const MeshArrays& arrays, double sharpAngle, const std::string& name) {
  try {
    const Parameterization param = parameterizationWithCreases(arrays, sharpAngle);
    EXPECT_EQ(param.nonExactConstraints, 0u) << name;
    EXPECT_EQ(param.maxTransitionError, 0.0) << name;
    EXPECT_EQ(param.isolineConstraintError, 0.0) << name;
  } catch (const InputError& e) {
    ADD_FAILURE() << name << ": " << e.what();
  }
}

}  // namespace

// Every crease and closure row is kept exactly whatever the order of the vertices and faces, and in
// the mirror image: the exact elimination chooses its pivots by index, and some orders give a row of
// halves only (it is now divided by its content) or chains of pivots 2 whose product leaves the 1/16
// grid (now solved again on a 1/1024 grid). Before: Joint at 60 degrees reordered had a crease row
// not enforced, or was refused ("the sharp edges constrain the parameterization more than it can
// keep exactly"); Fandisk at 30 mirrored had one not enforced, and its layout was not valid.
TEST(ParameterizationSuite, CreasesAreExactInAnyVertexOrderAndMirrored) {
  // A square frame (genus 1) and a ring of ten voxels with a chimney, their creases above 30
  // degrees, in 20 orders each and mirrored: before, 4 of the frame's 40 and 8 of the voxel ring's
  // 40 had crease rows not enforced or were refused.
  const std::vector<std::pair<std::string, Shape>> shapes = {
      {"frame", makeFrame(res(6, true, 0.1))},
      {"voxel ring", makeVoxelShape({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {2, 1, 0}, {2, 2, 0}, {1, 2, 0}, {0, 2, 0},
                                     {0, 1, 0}, {0, 0, 1}, {0, 0, 2}},
                                    res(3, true, 0.05))}};
  for (const auto& [name, shape] : shapes)
    for (unsigned seed = 1; seed <= 20; ++seed) {
      const MeshArrays order = reordered(shape.arrays, seed);
      expectExact(order, 30, name + " reordered " + std::to_string(seed));
      expectExact(mirrored(order), 30, name + " reordered " + std::to_string(seed) + " and mirrored");
    }
}

// The same on shared CAD meshes, where it was found.
TEST(ParameterizationSuite, SharedCreasesAreExactInAnyVertexOrderAndMirrored) {
  const std::string joint = sharedMesh("joint.obj"), fandisk = sharedMesh("fandisk.off");
  if (joint.empty() || fandisk.empty()) GTEST_SKIP() << "../shared/meshes not present";
  for (unsigned seed : {1u, 2u, 3u}) expectExact(reordered(readMeshFile(joint), seed), 60, "joint reordered " + std::to_string(seed));
  expectExact(mirrored(readMeshFile(fandisk)), 30, "fandisk mirrored");
  for (unsigned seed : {1u, 2u}) expectExact(reordered(readMeshFile(fandisk), seed), 30, "fandisk reordered " + std::to_string(seed));
}

// A singular ring can wind a full turn short of its cone with every triangle positive: the turn it
// misses is at a regular vertex next to it, whose ring winds twice (a branch point). Fans at the
// singular rings alone unwound them only with too many flips elsewhere; the branch points' fans too
// mend them. Fandisk 7k at 45 degrees: 16 of 200 orders had rings off their cones, 3 of them mended
// so (before: two valence-5 rings at 90 degrees each, and 8-corner patches in the layout).
TEST(ParameterizationSuite, SharedRingsOffTheirConesBesideBranchPointsAreMended) {
  const std::string fandisk = sharedMesh("fandisk_7k.off");
  if (fandisk.empty()) GTEST_SKIP() << "../shared/meshes not present";
  const std::vector<std::pair<unsigned, FieldGuidance>> orders = {
      {28u, FieldGuidance::Surface}, {66u, FieldGuidance::SmoothedCopy}, {84u, FieldGuidance::Surface}};
  for (const auto& [seed, guidance] : orders) {
    const Parameterization param = parameterizationWithCreases(reordered(readMeshFile(fandisk), seed), 45, guidance);
    EXPECT_EQ(param.windingDefects, 0u) << "fandisk 7k reordered " << seed;
    EXPECT_EQ(param.windingRepairs, 2u) << "fandisk 7k reordered " << seed;
    EXPECT_EQ(param.flippedAtSingularities, 0u) << "fandisk 7k reordered " << seed;
  }
}

// With unfoldAnywhere (runLayout's remedy for a layout that is not valid), flips left beside a
// singularity but outside its 1-ring, where the rounds and the ring repairs stop, get the positivity
// pass too. Fandisk 7k at 45 degrees, three vertex orders: 31, 28 and 32 flipped triangles beside its
// valence-5 singularities without it (5-corner patches), at most one with it.
TEST(ParameterizationSuite, SharedFlipsBesideSingularitiesAreUnfolded) {
  const std::string fandisk = sharedMesh("fandisk_7k.off");
  if (fandisk.empty()) GTEST_SKIP() << "../shared/meshes not present";
  for (unsigned seed : {2u, 3u, 4u}) {
    const MeshArrays order = reordered(readMeshFile(fandisk), seed);
    const std::string name = "fandisk 7k reordered " + std::to_string(seed);
    EXPECT_GT(parameterizationWithCreases(order, 45, FieldGuidance::Surface).flippedTriangles, 20u) << name;
    const Parameterization param = parameterizationWithCreases(order, 45, FieldGuidance::Surface, true);
    EXPECT_LE(param.flippedTriangles, 1u) << name;
    EXPECT_EQ(param.flippedAtSingularities, 0u) << name;
  }
}
