// Quad-mesh input: the quads as exact charts, the base complex, and layouts through the same stages.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numeric>
#include <optional>
#include <set>

#include "quadmatch/features.h"
#include "quadmatch/output_polygons.h"
#include "quadmatch/pipeline.h"
#include "quadmatch/quad_input.h"
#include "quadmatch/shapes.h"
#include "test_helpers.h"

using namespace quadmatch;

namespace {

ShapeOptions quadRes(int n) {
  ShapeOptions o = res(n);
  o.quads = true;
  return o;
}

struct WalkedSeparatrix {
  int from = -1, to = -1;  ///< irregular start; end vertex (irregular, or a regular boundary vertex)
  int edges = 0;
  bool endsIrregular = false;
};

/// An independent base complex from the quad index arrays alone (no OpenMesh, no triangulation):
/// at a regular interior vertex the walk continues along the one quad edge that shares no quad with
/// the edge it came in on.
struct IndependentBaseComplex {
  std::vector<WalkedSeparatrix> separatrices;
  size_t patches = 0;
};

IndependentBaseComplex walkEdgeLoops(const std::vector<std::array<int32_t, 4>>& quads, size_t nv, int forced = -1) {
  auto key = [](int a, int b) { return std::make_pair(std::min(a, b), std::max(a, b)); };
  std::map<std::pair<int, int>, std::vector<int>> quadsOfEdge;
  std::vector<std::set<int>> neighbours(nv);
  std::vector<int> valence(nv, 0);
  for (size_t q = 0; q < quads.size(); ++q)
    for (int k = 0; k < 4; ++k) {
      const int a = quads[q][k], b = quads[q][(k + 1) % 4];
      quadsOfEdge[key(a, b)].push_back(int(q));
      neighbours[a].insert(b);
      neighbours[b].insert(a);
      ++valence[a];
    }
  std::vector<char> boundary(nv, 0);
  std::set<std::pair<int, int>> cut;
  for (const auto& [e, qs] : quadsOfEdge)
    if (qs.size() == 1) {
      boundary[e.first] = boundary[e.second] = 1;
      cut.insert(e);
    }
  auto irregular = [&](int v) { return v == forced || valence[v] != (boundary[v] ? 2 : 4); };
  auto otherEdgeAt = [&](int q, int w, int u) {  // the edge of quad q at w that is not (w, u)
    for (int k = 0; k < 4; ++k)
      if (quads[q][k] == w) {
        const int prev = quads[q][(k + 3) % 4], next = quads[q][(k + 1) % 4];
        return prev == u ? next : prev;
      }
    return -1;
  };
  IndependentBaseComplex result;
  std::set<std::pair<int, int>> walkedStart;  // directed first edges already covered
  for (size_t s = 0; s < nv; ++s) {
    if (valence[s] == 0 || !irregular(int(s))) continue;
    for (int first : neighbours[s]) {
      if (walkedStart.count({int(s), first})) continue;
      WalkedSeparatrix sep;
      sep.from = int(s);
      int u = int(s), w = first;
      while (true) {
        ++sep.edges;
        cut.insert(key(u, w));
        if (boundary[w] || irregular(w)) break;
        const auto& qs = quadsOfEdge[key(u, w)];
        const int x1 = otherEdgeAt(qs[0], w, u), x2 = otherEdgeAt(qs[1], w, u);
        int next = -1;
        for (int n : neighbours[w])
          if (n != u && n != x1 && n != x2) next = n;
        u = w;
        w = next;
      }
      sep.to = w;
      sep.endsIrregular = irregular(w);
      walkedStart.insert({int(s), first});
      if (sep.endsIrregular) walkedStart.insert({w, u});
      result.separatrices.push_back(sep);
    }
  }
  // Patches: union-find over quads across uncut edges.
  std::vector<int> parent(quads.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> root = [&](int x) { return parent[x] == x ? x : parent[x] = root(parent[x]); };
  for (const auto& [e, qs] : quadsOfEdge)
    if (qs.size() == 2 && !cut.count(e)) parent[root(qs[0])] = root(qs[1]);
  std::set<int> roots;
  for (size_t q = 0; q < quads.size(); ++q) roots.insert(root(int(q)));
  result.patches = roots.size();
  return result;
}

LayoutResult layoutOf(const SurfaceMesh& surface, const std::vector<int>& sharp = {}, double timeLimit = 20) {
  LayoutOptions options;
  options.timeLimit = timeLimit;
  LayoutResult result;
  runLayout(surface, sharp, options, Context{}, result);
  return result;
}

/// The layout of a pure quad mesh of ../shared/meshes, laid out from its quads; none when absent.
std::optional<LayoutResult> sharedQuadLayout(const char* name) {
  const std::string path = sharedMesh(name);
  if (path.empty()) return std::nullopt;
  LayoutResult r = layoutOf(intakeMesh(readMeshFile(path)));
  EXPECT_TRUE(r.patches && r.quadStructure) << name;
  return r;
}

void expectExactCharts(const SurfaceMesh& surface, const Parameterization& param) {
  const TriMesh& mesh = surface.mesh;
  EXPECT_EQ(param.maxTransitionError, 0.0);
  EXPECT_EQ(param.flippedTriangles, 0u);
  for (auto e : mesh.edges()) {
    if (e.is_boundary()) continue;
    const auto h = e.h0(), o = e.h1();
    const Transition& t = param.transition[h.idx()];
    ASSERT_EQ(t.apply(param.cornerUV[h.idx()]), param.cornerUV[o.prev().idx()]);
    ASSERT_EQ(t.apply(param.cornerUV[h.prev().idx()]), param.cornerUV[o.idx()]);
    ASSERT_EQ(param.transition[o.idx()], t.inverse());
  }
}

}  // namespace

TEST(QuadInputSuite, QuadCubeHasEightValenceThreeCornersSixBasePatchesAndSixLayoutPatches) {
  Shape cube = makeCube(quadRes(4));
  SurfaceMesh surface = intakeMesh(cube.arrays);
  ASSERT_TRUE(isPureQuad(surface));
  EXPECT_EQ(surface.info.faceType, FaceType::Quad);
  const QuadStructure q = analyzeQuadStructure(surface);
  EXPECT_EQ(q.irregularVertices.size(), 8u);
  EXPECT_EQ(q.baseComplexPatches, 6u);
  EXPECT_EQ(q.baseComplexSeparatrices, 12u);
  for (int v : q.irregularVertices) EXPECT_EQ(q.quadValence[v], 3);

  LayoutResult r = layoutOf(surface);
  ASSERT_TRUE(r.quadStructure);
  ASSERT_TRUE(r.field);
  EXPECT_EQ(r.field->singularities.size(), 8u);
  for (const auto& s : r.field->singularities) EXPECT_EQ(s.valence, 3);
  EXPECT_EQ(r.field->indexSum4, 8);  // 4 x chi(sphere)
  // The combinatorial index agrees with the index of the field the quads define.
  const FaceFrames frames = computeFaceFrames(surface.mesh);
  EXPECT_EQ(computeIndices(surface.mesh, frames, r.field->power), r.field->index4);
  expectExactCharts(surface, *r.parameterization);
  ASSERT_TRUE(r.patches);
  EXPECT_TRUE(r.patches->valid);
  EXPECT_EQ(r.patches->patches, 6u);
  EXPECT_EQ(r.patches->uvFlipped, 0u);
}

TEST(QuadInputSuite, QuadTorusGetsAForcedVertexAndOneFourCornerPatch) {
  Shape torus = makeTorus(2.0, 0.7, quadRes(5));
  SurfaceMesh surface = intakeMesh(torus.arrays);
  ASSERT_TRUE(isPureQuad(surface));
  LayoutResult r = layoutOf(surface);
  ASSERT_TRUE(r.field && r.ports && r.patches);
  EXPECT_TRUE(r.field->singularities.empty());
  EXPECT_GE(r.ports->forcedVertex, 0);
  EXPECT_EQ(r.ports->ports.size(), 4u);
  EXPECT_EQ(r.quadStructure->baseComplexPatches, 1u);  // no separatrix: the base complex is the torus
  EXPECT_TRUE(r.patches->valid);
  EXPECT_EQ(r.patches->patches, 1u);
  EXPECT_EQ(r.patches->corners, 4u);  // all four at the forced vertex
  EXPECT_EQ(r.patches->uvFlipped, 0u);
  for (const auto& uv : r.patches->patchUV) {
    EXPECT_GE(uv[0], -1e-9);
    EXPECT_LE(uv[0], 1 + 1e-9);
  }
}

TEST(QuadInputSuite, BandWithoutInnerVerticesGetsAForcedRimVertexAndOneFourCornerPatch) {
  // Blender's cylinder without caps: one row of quads between two rims, every vertex on a rim and no
  // singularity. With no inner vertex to force, no separatrix started anywhere ("no layout"); a rim
  // vertex is forced instead, and the isoline it sends across cuts the band into one 4-corner disk.
  // Its isolines along the rim end back at it however long: with 32 quads round, laid out from its
  // quads, the rim is 32 units against an Lmax of 9, and they had stopped short of it.
  for (const int segments : {12, 32}) {
    MeshArrays band;
    for (int ring = 0; ring < 2; ++ring)
      for (int k = 0; k < segments; ++k)
        band.vertices.push_back({std::cos(2 * M_PI * k / segments), std::sin(2 * M_PI * k / segments), 1.5 * ring});
    for (int k = 0; k < segments; ++k) {
      const int next = (k + 1) % segments;
      band.faceSizes.push_back(4);
      band.faceIndices.insert(band.faceIndices.end(), {k, next, segments + next, segments + k});
    }
    for (const bool useQuads : {true, false}) {
      SCOPED_TRACE(std::to_string(segments) + (useQuads ? " quads round, from its quads" : " quads round, triangulated"));
      SurfaceMesh surface = intakeMesh(band);
      ASSERT_TRUE(isPureQuad(surface));
      LayoutOptions options;
      options.useQuadStructure = useQuads;
      options.timeLimit = 20;
      LayoutResult r;
      runLayout(surface, {}, options, Context{}, r);
      ASSERT_TRUE(r.field && r.ports && r.patches) << r.failure;
      EXPECT_TRUE(r.field->singularities.empty());
      ASSERT_EQ(r.ports->forcedVertices.size(), 1u);
      EXPECT_TRUE(surface.mesh.is_boundary(OpenMesh::VertexHandle(r.ports->forcedVertex)));
      EXPECT_EQ(r.ports->ports.size(), 3u);  // two along its rim, one across the band
      EXPECT_EQ(r.ports->countMismatches, 0u);
      EXPECT_TRUE(r.patches->valid) << r.invalidBecause;
      EXPECT_EQ(r.patches->patches, 1u);
      EXPECT_EQ(r.patches->corners, 4u);
      EXPECT_EQ(r.patches->uvFlipped, 0u);
    }
  }
}

TEST(QuadInputSuite, FlatGridSquareIsOnePatchWithFourBoundaryCorners) {
  Shape square = makeSquare(quadRes(6));
  SurfaceMesh surface = intakeMesh(square.arrays);
  const QuadStructure q = analyzeQuadStructure(surface);
  EXPECT_EQ(q.irregularVertices.size(), 4u);  // the corners: one quad each
  EXPECT_EQ(q.baseComplexPatches, 1u);
  LayoutResult r = layoutOf(surface);
  ASSERT_TRUE(r.patches);
  EXPECT_TRUE(r.patches->valid);
  EXPECT_EQ(r.patches->patches, 1u);
  EXPECT_EQ(r.field->indexSum4, 4);  // 4 x chi(disk)
}

TEST(QuadInputSuite, QuadPathCanBeSwitchedOff) {
  Shape cube = makeCube(quadRes(4));
  SurfaceMesh surface = intakeMesh(cube.arrays);
  LayoutOptions options;
  options.useQuadStructure = false;
  options.stopAfter = Stage::Field;
  LayoutResult r;
  runLayout(surface, sharpEdgesToMeshEdges(surface, cube.sharpEdges), options, Context{}, r);
  EXPECT_FALSE(r.quadStructure);
  EXPECT_EQ(r.field->singularities.size(), 8u);  // the solved field, aligned to the marked creases
}

// A triangle mesh cut into 3 quads per triangle (one Catmull-Clark step: every face centre and every
// old vertex irregular, half the vertices) stands for a remesher's quads (Blender's voxel remesh: 48 %
// irregular), whose base complex is about a patch per quad (the voxel-remeshed Suzanne 5500 patches,
// 53 by the cross field). Such quads are left to the cross field, and followed when asked for.
TEST(QuadInputSuite, QuadsWithMostVerticesIrregularAreLeftToTheCrossField) {
  const Shape sphere = makeSphere(res(6));
  MeshArrays quads;
  quads.vertices = sphere.arrays.vertices;
  std::map<std::pair<int32_t, int32_t>, int32_t> midpointOf;
  auto midpoint = [&](int32_t a, int32_t b) {
    const auto key = std::minmax(a, b);
    auto [it, inserted] = midpointOf.emplace(key, int32_t(quads.vertices.size()));
    if (inserted) {
      const auto &p = quads.vertices[size_t(a)], &q = quads.vertices[size_t(b)];
      quads.vertices.push_back({(p[0] + q[0]) / 2, (p[1] + q[1]) / 2, (p[2] + q[2]) / 2});
    }
    return it->second;
  };
  for (size_t f = 0; f < sphere.arrays.faceSizes.size(); ++f) {
    const int32_t* t = &sphere.arrays.faceIndices[3 * f];
    const auto &a = quads.vertices[size_t(t[0])], &b = quads.vertices[size_t(t[1])], &c = quads.vertices[size_t(t[2])];
    const int32_t centre = int32_t(quads.vertices.size());
    quads.vertices.push_back({(a[0] + b[0] + c[0]) / 3, (a[1] + b[1] + c[1]) / 3, (a[2] + b[2] + c[2]) / 3});
    for (int k = 0; k < 3; ++k) {
      quads.faceSizes.push_back(4);
      quads.faceIndices.insert(quads.faceIndices.end(),
                               {t[k], midpoint(t[k], t[(k + 1) % 3]), centre, midpoint(t[(k + 2) % 3], t[k])});
    }
  }
  const SurfaceMesh surface = intakeMesh(quads);
  ASSERT_EQ(surface.info.faceType, FaceType::Quad);
  LayoutOptions options;
  options.timeLimit = 20;
  LayoutResult remeshed;
  runLayout(surface, {}, options, Context{}, remeshed);
  EXPECT_FALSE(remeshed.quadStructure);
  EXPECT_GT(remeshed.quadIrregularVertices, surface.mesh.n_vertices() / 3);
  EXPECT_NE(remeshed.quadsNotFollowedBecause.find("of its vertices are irregular"), std::string::npos)
      << remeshed.quadsNotFollowedBecause;
  ASSERT_TRUE(remeshed.patches);
  EXPECT_TRUE(remeshed.patches->valid) << remeshed.invalidBecause;
  options.maxIrregularFraction = 1;  // followed all the same
  LayoutResult followed;
  runLayout(surface, {}, options, Context{}, followed);
  ASSERT_TRUE(followed.quadStructure);
  EXPECT_TRUE(followed.quadsNotFollowedBecause.empty());
  ASSERT_TRUE(followed.patches);
  EXPECT_GT(followed.patches->patches, 2 * remeshed.patches->patches);
  // A regular quad mesh is followed with the default.
  const Shape cube = makeCube(quadRes(3));
  const SurfaceMesh regular = intakeMesh(cube.arrays);
  LayoutOptions fieldOnly;
  fieldOnly.stopAfter = Stage::Field;
  LayoutResult cubeRun;
  runLayout(regular, {}, fieldOnly, Context{}, cubeRun);
  EXPECT_TRUE(cubeRun.quadStructure);
  EXPECT_EQ(cubeRun.quadIrregularVertices, 8u);
}

TEST(QuadInputSuite, QuadDominantInputTakesTheTrianglePipeline) {
  Shape cube = makeCube(quadRes(3));
  // Split one quad into two triangles: the mesh is no longer pure quad.
  auto& a = cube.arrays;
  const std::array<int32_t, 4> q{a.faceIndices[0], a.faceIndices[1], a.faceIndices[2], a.faceIndices[3]};
  a.faceSizes[0] = 3;
  a.faceIndices.erase(a.faceIndices.begin(), a.faceIndices.begin() + 4);
  a.faceIndices.insert(a.faceIndices.begin(), {q[0], q[1], q[2]});
  addTriangle(a, q[0], q[2], q[3]);
  SurfaceMesh surface = intakeMesh(a);
  EXPECT_EQ(surface.info.faceType, FaceType::Mixed);
  EXPECT_FALSE(isPureQuad(surface));
  LayoutOptions options;
  options.stopAfter = Stage::Field;
  LayoutResult r;
  runLayout(surface, sharpEdgesToMeshEdges(surface, cube.sharpEdges), options, Context{}, r);
  EXPECT_FALSE(r.quadStructure);
  EXPECT_EQ(r.field->indexSum4, 8);
}

TEST(QuadInputSuite, SharpDiagonalIsASpecificError) {
  Shape square = makeSquare(quadRes(2));
  SurfaceMesh surface = intakeMesh(square.arrays);
  const auto& quad = surface.quads[0];
  const VertexPair diagonal{surface.vertexToInput[quad[0]], surface.vertexToInput[quad[2]]};
  const std::vector<int> sharp = sharpEdgesToMeshEdges(surface, {diagonal});
  EXPECT_INPUT_ERROR(layoutOf(surface, sharp), "diagonal of a quad");
}

// An auto-sharp angle on quad input marks quad edges only: a twisted quad's diagonal (the user
// never sees it) bends by up to 60 degrees here and was marked, which made the layout an error
// ("sharp edge ... is a diagonal of a quad") the user could do nothing about.
TEST(QuadInputSuite, SharpAngleLeavesTheQuadsDiagonalsAlone) {
  Shape saddle = makeSquare(quadRes(4));
  for (auto& p : saddle.arrays.vertices) p[2] = 8.0 * (p[0] - 0.5) * (p[1] - 0.5);  // z = 8xy: non-planar quads
  SurfaceMesh surface = intakeMesh(saddle.arrays);
  ASSERT_TRUE(isPureQuad(surface));
  const QuadStructure quads = analyzeQuadStructure(surface);
  FeatureOptions byAngle;
  byAngle.sharpAngleDeg = 5;
  const Features all = detectFeatures(surface.mesh, {}, byAngle);  // without the input faces
  size_t diagonalsMarked = 0;
  for (auto e : surface.mesh.edges()) diagonalsMarked += all.isSharpEdge[e.idx()] && quads.isDiagonal[e.idx()];
  ASSERT_GT(diagonalsMarked, 0u);  // the premise: their bend is above the angle
  const Features features = detectFeatures(surface.mesh, {}, byAngle, &surface.triangleToInputFace);
  for (auto e : surface.mesh.edges()) EXPECT_FALSE(features.isSharpEdge[e.idx()] && quads.isDiagonal[e.idx()]);
  LayoutOptions options;
  options.features.sharpAngleDeg = 5;
  LayoutResult r;
  runLayout(surface, {}, options, Context{}, r);
  EXPECT_TRUE(r.failure.empty()) << r.failure;
  ASSERT_TRUE(r.quadStructure && r.patches);
  EXPECT_TRUE(r.patches->valid);
}

// The base complex of every pure quad mesh in ../shared equals the independent walk, and the graph
// built from the quad charts contains exactly the walk's closed separatrices (same ends, same length).
TEST(QuadInputSuite, BaseComplexAndClosedSeparatricesMatchAnIndependentWalkOnSharedQuadMeshes) {
  const char* names[] = {"fertility_quad.off", "fandisk_quads.off", "fandisk_quad_qex.obj", "botijo_quad_miq.obj",
                         "botijo_quad_qc.obj", "bunny_quad.obj", "spot_quad.obj", "horse_quad.obj",
                         "armadillo_quad.obj", "dragon_quad.obj", "halftunnel_quad.off", "torus_quad.off"};
  int tested = 0;
  for (const char* name : names) {
    const std::string path = sharedMesh(name);
    if (path.empty()) continue;
    SCOPED_TRACE(name);
    SurfaceMesh surface = intakeMesh(readMeshFile(path));
    ASSERT_TRUE(isPureQuad(surface));
    const QuadStructure q = analyzeQuadStructure(surface);
    const IndependentBaseComplex walk = walkEdgeLoops(surface.quads, surface.mesh.n_vertices());
    EXPECT_EQ(q.baseComplexPatches, walk.patches);
    EXPECT_EQ(q.baseComplexSeparatrices, walk.separatrices.size());

    Features features = detectFeatures(surface.mesh, {}, {});
    const FaceFrames frames = computeFaceFrames(surface.mesh);
    const Parameterization charts = quadParameterization(surface, q, frames, features);
    expectExactCharts(surface, charts);
    const CrossField field = quadCrossField(surface, q, charts, features);
    const PortSet ports = computePorts(surface.mesh, field, charts);
    EXPECT_EQ(ports.countMismatches, 0u);
    GraphOptions graphOptions;
    graphOptions.rho = 0;  // no spiral stop: every isoline runs to its end
    graphOptions.lmaxFactor = 1e3;
    graphOptions.diagonal = surface.info.bboxDiagonal;
    const SingularityGraph g = buildSingularityGraph(surface.mesh, features, charts, ports, graphOptions, Context{});
    std::multiset<std::tuple<int, int, long>> fromWalk, fromGraph;
    // The graph has the forced vertex of a surface without singularities as a singularity too.
    const IndependentBaseComplex walkFromPorts =
        walkEdgeLoops(surface.quads, surface.mesh.n_vertices(), ports.forcedVertex);
    for (const auto& s : walkFromPorts.separatrices)
      if (s.endsIrregular) fromWalk.insert({std::min(s.from, s.to), std::max(s.from, s.to), long(s.edges)});
    for (size_t e = 0; e < g.graph.edges.size(); ++e) {
      if (g.origins[e].kind != EdgeOrigin::Closed) continue;
      const auto& edge = g.graph.edges[e];
      const int a = g.graph.ports[edge.u].vertex, b = g.graph.ports[edge.v].vertex;
      EXPECT_EQ(edge.lHeight, 0.0);
      fromGraph.insert({std::min(a, b), std::max(a, b), std::lround(edge.lBase)});
    }
    std::vector<std::tuple<int, int, long>> onlyWalk, onlyGraph;
    std::set_difference(fromWalk.begin(), fromWalk.end(), fromGraph.begin(), fromGraph.end(), std::back_inserter(onlyWalk));
    std::set_difference(fromGraph.begin(), fromGraph.end(), fromWalk.begin(), fromWalk.end(), std::back_inserter(onlyGraph));
    auto describe = [&](const std::vector<std::tuple<int, int, long>>& list) {
      std::string text;
      for (const auto& [a, b, l] : list)
        text += " (" + std::to_string(a) + (surface.mesh.is_boundary(OpenMesh::VertexHandle(a)) ? "b" : "") + "," +
                std::to_string(b) + (surface.mesh.is_boundary(OpenMesh::VertexHandle(b)) ? "b" : "") + "," +
                std::to_string(l) + ")";
      return text;
    };
    EXPECT_TRUE(onlyWalk.empty() && onlyGraph.empty())
        << "only in the walk:" << describe(onlyWalk) << "; only in the graph:" << describe(onlyGraph);
    ++tested;
  }
  if (tested == 0) GTEST_SKIP() << "../shared/meshes not present";
}

// Horse quad, Botijo QC and Dragon quad each had one small patch whose corners are so nearly
// collinear in uv that the projective map to the square gave NaN UVs, which the flip count (a
// comparison) let through as not flipped; such a patch now gets the square embedding.
TEST(QuadInputSuite, PatchUVsAreFiniteAndPositiveOnSharedQuadMeshes) {
  int tested = 0;
  for (const char* name : {"horse_quad.obj", "botijo_quad_qc.obj"}) {
    SCOPED_TRACE(name);
    const std::optional<LayoutResult> layout = sharedQuadLayout(name);
    if (!layout) continue;
    const LayoutResult& r = *layout;
    ASSERT_TRUE(r.patches && r.quadStructure);
    EXPECT_TRUE(r.patches->valid);
    EXPECT_EQ(r.patches->uvFlipped, 0u);
    const auto& mesh = r.patches->mesh;
    size_t notFinite = 0, notPositive = 0;
    for (auto f : mesh.faces()) {
      std::array<std::array<double, 2>, 3> uv;
      int k = 0;
      for (auto h : mesh.fh_range(f)) uv[k++] = r.patches->patchUV[h.idx()];
      for (const auto& q : uv) notFinite += !(std::isfinite(q[0]) && std::isfinite(q[1]));
      notPositive += !((uv[1][0] - uv[0][0]) * (uv[2][1] - uv[0][1]) - (uv[1][1] - uv[0][1]) * (uv[2][0] - uv[0][0]) > 0);
    }
    EXPECT_EQ(notFinite, 0u);
    EXPECT_EQ(notPositive, 0u);
    ++tested;
  }
  if (tested == 0) GTEST_SKIP() << "../shared/meshes not present";
}

// The paper's Table 1 models: valid layouts, far coarser than the base complex and than SQD's
// (Fandisk 88, Fertility 253 patches).
TEST(QuadInputSuite, SharedQuadMeshesGiveValidLayoutsCoarserThanBaseComplexAndSQD) {
  const std::pair<const char*, size_t> models[] = {{"fandisk_quads.off", 88}, {"fertility_quad.off", 253}};
  int tested = 0;
  for (const auto& [name, sqd] : models) {
    SCOPED_TRACE(name);
    const std::optional<LayoutResult> layout = sharedQuadLayout(name);
    if (!layout) continue;
    const LayoutResult& r = *layout;
    ASSERT_TRUE(r.patches && r.quadStructure);
    EXPECT_TRUE(r.patches->valid) << r.patches->nonQuadPatches << " non-quad patches";
    EXPECT_LT(r.patches->patches, sqd);
    EXPECT_LT(3 * r.patches->patches, r.quadStructure->baseComplexPatches);
    EXPECT_EQ(r.patches->uvFlipped, 0u);
    EXPECT_EQ(r.untraceableBecause.count("no_start_sector"), 0u);
    ++tested;
  }
  if (tested == 0) GTEST_SKIP() << "../shared/meshes not present";
}

// Armadillo's quad mesh: long separatrices that wind round the limbs cross themselves; each such
// point is a corner of the four patches around it (it used to be missed: 11 "non-quad" patches).
// The matching's optimum takes 4-21 s from run to run on this VM (CBC's search follows wall-clock
// budgets), so the test gives it the CLI's default 60 s: it is about the corners, not the speed.
TEST(QuadInputSuite, SelfCrossingSeparatricesMakeCorners) {
  const std::string path = sharedMesh("armadillo_quad.obj");
  if (path.empty()) GTEST_SKIP() << "../shared/meshes not present";
  SurfaceMesh surface = intakeMesh(readMeshFile(path));
  LayoutResult r = layoutOf(surface, {}, 60);
  ASSERT_TRUE(r.patches);
  EXPECT_GT(r.patches->selfCrossings, 0u);
  EXPECT_EQ(r.patches->kinks, 0u);
  EXPECT_TRUE(r.patches->valid) << r.patches->nonQuadPatches << " non-quad patches";
  EXPECT_EQ(r.patches->corners, 4 * r.patches->patches);
  EXPECT_EQ(r.patches->uvFlipped, 0u);
}

// Several connected components in one mesh: each is laid out (a component without singularities
// gets its own forced vertex), and patches never span components.
TEST(QuadInputSuite, EveryConnectedComponentIsLaidOut) {
  Shape cube = makeCube(quadRes(3));
  Shape torus = makeTorus(2.0, 0.7, quadRes(5));
  MeshArrays both = cube.arrays;
  const int32_t offset = int32_t(both.vertices.size());
  for (auto p : torus.arrays.vertices) both.vertices.push_back({p[0] + 10.0, p[1], p[2]});
  both.faceSizes.insert(both.faceSizes.end(), torus.arrays.faceSizes.begin(), torus.arrays.faceSizes.end());
  for (int32_t i : torus.arrays.faceIndices) both.faceIndices.push_back(i + offset);
  SurfaceMesh surface = intakeMesh(both);
  EXPECT_EQ(surface.info.components, 2u);
  LayoutResult r = layoutOf(surface);
  ASSERT_TRUE(r.ports && r.patches);
  EXPECT_EQ(r.ports->forcedVertices.size(), 1u);  // the torus
  EXPECT_TRUE(r.patches->valid);
  EXPECT_EQ(r.patches->patches, 7u);  // 6 cube faces + the torus cut along two loops
  EXPECT_EQ(r.patches->uvFlipped, 0u);
}

TEST(QuadInputSuite, OutputPolygonsAreTheUncutInputPolygonsAndTheRestTriangles) {
  // A quad sphere laid out by a solved field (not along its quads): the layout curves cut some quads.
  Shape sphere = makeSphere(quadRes(4));
  SurfaceMesh surface = intakeMesh(sphere.arrays);
  LayoutOptions options;
  options.useQuadStructure = false;
  LayoutResult r;
  runLayout(surface, {}, options, Context{}, r);
  ASSERT_TRUE(r.patches && r.patches->valid);
  const PatchLayout& layout = *r.patches;
  const OutputPolygons out =
      computeOutputPolygons(sphere.arrays, surface, layout, computeSourceCorners(surface.mesh, layout));
  const size_t quads = sphere.arrays.numFaces();
  EXPECT_GT(out.wholeInputPolygons, quads / 3);
  EXPECT_LT(out.wholeInputPolygons, quads);  // some are cut
  // Every triangle of the split mesh is in exactly one polygon: itself, or a whole quad (2 each).
  size_t covered = 0, loops = 0;
  for (int32_t n : out.loopTotal) {
    covered += size_t(n) - 2;
    loops += size_t(n);
  }
  EXPECT_EQ(covered, layout.mesh.n_faces());
  ASSERT_EQ(loops, out.corner.size());
  std::vector<OpenMesh::HalfedgeHandle> halfedgeOfCorner;
  for (auto f : layout.mesh.faces())
    for (auto h : layout.mesh.fh_range(f)) halfedgeOfCorner.push_back(h);
  std::map<std::vector<int>, size_t> inputQuad;  // the input quads by their rounded corners, in order
  const auto key = [](const Vec3& p) { return std::array<long, 3>{lround(p[0] * 1e6), lround(p[1] * 1e6), lround(p[2] * 1e6)}; };
  std::map<std::array<long, 3>, int> vertexAt;
  for (size_t v = 0; v < sphere.arrays.vertices.size(); ++v) {
    const auto& p = sphere.arrays.vertices[v];
    vertexAt[key(Vec3(p[0], p[1], p[2]))] = int(v);
  }
  size_t l = 0, whole = 0;
  for (size_t q = 0; q < out.loopTotal.size(); ++q) {
    const int32_t n = out.loopTotal[q];
    std::vector<int> vertices;
    std::vector<std::array<double, 2>> uv;
    for (int32_t j = 0; j < n; ++j, ++l) {
      const auto h = halfedgeOfCorner[size_t(out.corner[l])];
      EXPECT_EQ(layout.patchOfFace[layout.mesh.face_handle(h).idx()], layout.patchOfFace[out.triangle[q]]);
      const auto at = vertexAt.find(key(layout.mesh.point(layout.mesh.to_vertex_handle(h))));
      vertices.push_back(at == vertexAt.end() ? -1 : at->second);
      uv.push_back(layout.patchUV[h.idx()]);
    }
    if (n == 3) continue;
    ++whole;
    // A whole polygon is an input quad with its own vertex order (up to where it starts) ...
    bool isInputQuad = false;
    for (size_t f = 0; f < quads && !isInputQuad; ++f)
      for (int s = 0; s < 4 && !isInputQuad; ++s) {
        bool same = true;
        for (int j = 0; j < 4; ++j) same = same && sphere.arrays.faceIndices[4 * f + size_t((j + s) % 4)] == vertices[j];
        isInputQuad = same;
      }
    EXPECT_TRUE(isInputQuad) << "polygon " << q;
    // ... and turns left at every corner in its patch's UVs.
    for (int j = 0; j < n; ++j) {
      const auto &a = uv[j], &b = uv[(j + 1) % n], &c = uv[(j + 2) % n];
      EXPECT_GT((b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]), 0.0) << "polygon " << q;
    }
  }
  EXPECT_EQ(whole, out.wholeInputPolygons);
}
