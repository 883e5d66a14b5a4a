#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>
#include <map>
#include <optional>
#include <tuple>
#include <nlohmann/json.hpp>

#include "quadmatch/geometry.h"
#include "quadmatch/parameterization.h"
#include "quadmatch/pipeline.h"
#include "quadmatch/refinement.h"
#include "quadmatch/shapes.h"
#include "test_helpers.h"

using namespace quadmatch;

namespace {

LayoutResult layoutOf(const Shape& shape, bool sharp = true, const LayoutOptions& options = {}) {
  SurfaceMesh surface = intakeMesh(shape.arrays);
  const std::vector<int> sharpEdges = sharp ? sharpEdgesToMeshEdges(surface, shape.sharpEdges) : std::vector<int>{};
  prepareSurface(surface, sharpEdges, options);  // as the CLI and the add-on do
  LayoutResult result;
  try {
    runLayout(surface, sharpEdges, options, Context{}, result);
  } catch (const NotImplementedError&) {
    ADD_FAILURE() << "a stage is not implemented";
  }
  return result;
}

/// The layout of `surface` with every edge above the angle sharp, prepared in place as the CLI does.
LayoutResult layoutWithSharpAngle(SurfaceMesh& surface, double sharpAngleDeg) {
  LayoutOptions options;
  options.features.sharpAngleDeg = sharpAngleDeg;
  prepareSurface(surface, {}, options);
  LayoutResult result;
  runLayout(surface, {}, options, Context{}, result);
  return result;
}

/// A shared mesh as a surface, or nothing when ../shared/meshes is not present.
std::optional<SurfaceMesh> sharedSurface(const std::string& name) {
  const std::string path = sharedMesh(name);
  if (path.empty()) return std::nullopt;
  return intakeMesh(readMeshFile(path));
}

/// runLayout with the CLI's defaults but a 20 s matching limit, and the given field guidance.
LayoutResult layoutWithGuidance(const SurfaceMesh& surface, FieldGuidance guidance) {
  LayoutOptions options;
  options.timeLimit = 20;
  options.field.guidance = guidance;
  LayoutResult result;
  runLayout(surface, {}, options, Context{}, result);
  return result;
}

/// `kept` is a valid layout of quads, shorter than `other` (matching objective and patches).
void expectValidAndShorter(const LayoutResult& kept, const LayoutResult& other) {
  EXPECT_TRUE(kept.patches->valid);
  EXPECT_EQ(kept.patches->corners, 4 * kept.patches->patches);
  EXPECT_LT(kept.matching->objective, other.matching->objective);
  EXPECT_LT(kept.patches->patches, other.patches->patches);
}

/// The edges the sharp angle marks (after its noise is left out): to give them as the user's.
std::vector<int> edgesSharpByAngle(const TriMesh& mesh, double degrees) {
  FeatureOptions byAngle;
  byAngle.sharpAngleDeg = degrees;
  const Features features = detectFeatures(mesh, {}, byAngle);
  std::vector<int> edges;
  for (auto e : mesh.edges())
    if (features.isSharpEdge[e.idx()]) edges.push_back(e.idx());
  return edges;
}

/// Edges of the split mesh whose two faces' normals are more than `degrees` apart but which lie
/// inside one patch (a crease running through a patch); `sharp` counts all such edges.
size_t sharpEdgesInsidePatches(const PatchLayout& p, double degrees, size_t* sharp = nullptr) {
  size_t inside = 0, all = 0;
  for (auto e : p.mesh.edges()) {
    if (e.is_boundary()) continue;
    const Vec3 n0 = p.mesh.calc_face_normal(e.h0().face()), n1 = p.mesh.calc_face_normal(e.h1().face());
    if (dot(n0, n1) > std::cos(degrees * M_PI / 180)) continue;
    ++all;
    inside += p.patchOfFace[e.h0().face().idx()] == p.patchOfFace[e.h1().face().idx()];
  }
  if (sharp) *sharp = all;
  return inside;
}

double area(const TriMesh& mesh) {
  double a = 0;
  for (auto f : mesh.faces()) a += mesh.calc_face_area(f);
  return a;
}

}  // namespace

// The curvature guidance of a UV sphere's thin pole triangles winds once round each pole (index +1,
// valence 0: no quad layout, and the solve used to end in "no layout"). The guidance is dropped
// around them (and where the poles' fans are very thin, 128 x 12, their spokes made stiffer) and the
// field splits them into index +1/4 singularities: a cube-like layout. The same with either guidance
// (the repair then acts on the smoothed copy's field).
TEST(PatchLayoutSuite, UVSphereGetsEightCubeCornersAndAValidLayout) {
  for (FieldGuidance guidance : {FieldGuidance::Surface, FieldGuidance::Auto})
    for (auto [segments, rings] : {std::pair{32, 16}, std::pair{32, 8}, std::pair{64, 16}, std::pair{128, 12}}) {
      LayoutOptions options;
      options.field.guidance = guidance;
      LayoutResult r = layoutOf(makeUVSphere(segments, rings), true, options);
      const std::string name = std::to_string(segments) + "x" + std::to_string(rings) +
                               (guidance == FieldGuidance::Auto ? " auto" : " surface");
      ASSERT_TRUE(r.field && r.patches) << name;
      if (guidance == FieldGuidance::Surface) {
        EXPECT_TRUE(r.field->guidanceDroppedFaces > 0 || r.field->stiffenedFans > 0) << name;
        if (segments == 128) EXPECT_GT(r.field->stiffenedFans, 0u) << name;
      }
      EXPECT_EQ(r.field->singularities.size(), 8u) << name;
      for (const auto& singularity : r.field->singularities) EXPECT_EQ(singularity.index4, 1) << name;
      EXPECT_EQ(r.parameterization->flippedAtSingularities, 0u) << name;
      EXPECT_TRUE(r.patches->valid) << name << ": " << r.patches->nonQuadPatches << " non-quad patches";
      EXPECT_GE(r.patches->patches, 6u) << name;
      EXPECT_EQ(r.patches->corners, 4 * r.patches->patches) << name;
      EXPECT_EQ(r.patches->uvFlipped, 0u) << name;
    }
}

TEST(PatchLayoutSuite, CubeHasSixPatchesOnePerFace) {
  Shape cube = makeCube(res(4, true));
  LayoutResult r = layoutOf(cube);
  ASSERT_TRUE(r.patches);
  const PatchLayout& p = *r.patches;
  EXPECT_TRUE(p.valid);
  EXPECT_EQ(p.patches, 6u);
  EXPECT_EQ(p.corners, 24u);
  EXPECT_NEAR(area(p.mesh), 6.0, 1e-9);
  // Every patch lies in one face of the cube: all its triangles share one normal.
  std::vector<Vec3> normal(p.patches, Vec3(0, 0, 0));
  for (auto f : p.mesh.faces()) {
    const Vec3 n = p.mesh.calc_face_normal(f);
    Vec3& ref = normal[p.patchOfFace[f.idx()]];
    if (ref.sqrnorm() == 0) ref = n;
    EXPECT_GT(dot(ref, n), 1 - 1e-9);
  }
  EXPECT_LT(p.rsdAnglesPercent, 1e-6);
  // Per-patch UVs fill the unit square without flips; scaled to the patches' integer sizes they are
  // the faces themselves (a face of side 1 / h = 57.7 units gets 58: area off by 1 percent).
  EXPECT_EQ(p.uvFlipped, 0u);
  for (const auto& d : {p.uvDistortion, p.uvSizedDistortion}) {
    EXPECT_LT(d.angleMean, 1.0 + 1e-6);
    EXPECT_LT(d.angleP95, 1.0 + 1e-6);
    EXPECT_LT(d.areaP95, 1.02);
  }
  EXPECT_LT(p.uvDistortion.areaP95, 1.0 + 1e-6);  // its own square: the face itself
  EXPECT_GT(p.uvSizedDistortion.areaMean, 1.005);  // 58 x 58 for 57.7 x 57.7
  EXPECT_EQ(p.uvDistortion.collapsed, 0u);
  {
    // One UV triangle squeezed almost flat (still positive): counted as collapsed, and the means
    // (an area-weighted mean over ratios that would reach 1e7 there) stay those of the rest.
    PatchLayout squeezed = p;
    const auto f = *squeezed.mesh.faces().begin();
    std::array<int, 3> hs{};
    int k = 0;
    for (auto h : squeezed.mesh.fh_range(f)) hs[k++] = h.idx();
    auto& uv = squeezed.patchUV;
    for (int c = 0; c < 2; ++c) {
      const double mid = 0.5 * (uv[hs[0]][c] + uv[hs[1]][c]);
      uv[hs[2]][c] = mid + 1e-7 * (uv[hs[2]][c] - mid);
    }
    std::vector<std::array<double, 2>> own(squeezed.patches);
    for (size_t i = 0; i < own.size(); ++i) own[i] = {double(p.patchSize[i][0]), double(p.patchSize[i][1])};
    const PatchLayout::UVDistortion d = measureUVDistortion(*r.parameterization, squeezed, own);
    EXPECT_EQ(d.collapsed, 1u);
    EXPECT_LT(d.angleMean, 1.0 + 1e-6);
    EXPECT_LT(d.areaMean, 1.02);
  }
  for (auto h : p.mesh.halfedges()) {
    if (h.is_boundary()) continue;
    for (int c = 0; c < 2; ++c) {
      EXPECT_GE(p.patchUV[h.idx()][c], -1e-9);
      EXPECT_LE(p.patchUV[h.idx()][c], 1 + 1e-9);
    }
  }
}

TEST(PatchLayoutSuite, FlatSquareAndLShape) {
  LayoutResult square = layoutOf(makeSquare(res(5, true)));
  ASSERT_TRUE(square.patches);
  EXPECT_TRUE(square.patches->valid);
  EXPECT_EQ(square.patches->patches, 1u);
  LayoutResult lshape = layoutOf(makeLShape(res(4)));
  ASSERT_TRUE(lshape.patches);
  EXPECT_TRUE(lshape.patches->valid);
  // The minimum for an L: the concave corner's two inward separatrices cut it into 3 rectangles.
  EXPECT_EQ(lshape.patches->patches, 3u);
  EXPECT_NEAR(area(lshape.patches->mesh), 3.0, 1e-9);
}

// A curve that passes a vertex 1e-9 away cuts the corners of the triangles there by a chord of that
// length. The split used to compare the side test's cross product (distance x chord length) with
// the face's size squared: such a chord did not split its corner off, and the two sides of the
// curve were one patch, joined round the vertex (Cheese: 9 octagons, on both sides of a separatrix
// along a crease through mesh vertices).
TEST(PatchLayoutSuite, CurvePassingAVertexAtAHairsBreadthStillSplitsTheSquare) {
  const Shape shape = makeSquare(res(4));
  SurfaceMesh surface = intakeMesh(shape.arrays);
  LayoutOptions options;
  options.stopAfter = Stage::Parameterization;
  LayoutResult result;
  runLayout(surface, {}, options, Context{}, result);
  ASSERT_TRUE(result.parameterization);
  const TriMesh& mesh = surface.mesh;
  for (double offset : {1e-9, -1e-9, 1e-7, 0.0013}) {
    // The straight line y = y0 across the square: its crossings with the mesh edges, left to right
    // (vertices sit on y = k/4, so the line passes the row y = 1/2 at `offset`).
    const double y0 = 0.5 + offset;
    std::vector<std::pair<double, SurfacePoint>> crossings;
    for (auto e : mesh.edges()) {
      const auto h = mesh.halfedge_handle(e, 0);
      const Vec3 a = mesh.point(mesh.from_vertex_handle(h)), b = mesh.point(mesh.to_vertex_handle(h));
      if ((a[1] - y0) * (b[1] - y0) >= 0) continue;
      const double t = (y0 - a[1]) / (b[1] - a[1]);
      crossings.push_back({a[0] + t * (b[0] - a[0]), SurfacePoint{-1, e.idx(), t}});
    }
    std::sort(crossings.begin(), crossings.end(), [](const auto& p, const auto& q) { return p.first < q.first; });
    SeparatrixGeometry curves;
    LayoutCurve curve;
    curve.edge = 0;  // (a graph edge id: -1 would be no curve)
    for (const auto& [x, point] : crossings) {
      curve.path.push_back(point);
      curve.points.push_back(point.position(mesh));
    }
    curves.curves.push_back(curve);
    const PatchLayout layout = buildPatchLayout(mesh, *result.parameterization, curves, Context{});
    ASSERT_EQ(layout.patches, 2u) << "offset " << offset;
    std::vector<double> patchArea(2, 0.0);
    for (auto f : layout.mesh.faces()) patchArea[layout.patchOfFace[f.idx()]] += layout.mesh.calc_face_area(f);
    std::sort(patchArea.begin(), patchArea.end());
    EXPECT_NEAR(patchArea[0], 0.5 - std::abs(offset), 1e-12) << "offset " << offset;
    EXPECT_NEAR(patchArea[1], 0.5 + std::abs(offset), 1e-12) << "offset " << offset;
  }
}

// Flat triangles with a 40, 30 or 18 degree corner: a valid pure-quad layout (before the cusp repair
// of the field, "no layout").
TEST(PatchLayoutSuite, FlatTrianglesWithSharpCornersGetAValidLayout) {
  for (double width : {1.2, std::sqrt(3.0), 3.0}) {
    LayoutResult r = layoutOf(makeFlatTriangle(width, 20));
    ASSERT_TRUE(r.patches) << "width " << width << ": " << r.failure;
    EXPECT_TRUE(r.patches->valid) << "width " << width;
    EXPECT_EQ(r.patches->nonQuadPatches, 0u) << "width " << width;
    EXPECT_EQ(r.patches->uvFlipped, 0u) << "width " << width;
    EXPECT_NEAR(area(r.patches->mesh), width / 2, 1e-9) << "width " << width;
  }
}

// A file with one triangle: the disc needs +4 quarter turns, its corners give 3, and it has no inner
// vertex nor inner edge to hold the last (before, "no layout: no perfect matching exists"). Split at
// its centroid, the triangle becomes three quads round a valence-3 vertex, whatever its shape.
TEST(PatchLayoutSuite, LoneTriangleIsSplitAtItsCentroidAndGetsThreeQuads) {
  for (const std::array<double, 2> apex : {std::array<double, 2>{0.5, std::sqrt(0.75)}, {0.0, 1.0}, {0.2, 0.4}}) {
    Shape lone;
    lone.arrays.vertices = {{0, 0, 0}, {1, 0, 0}, {apex[0], apex[1], 0}};
    lone.arrays.faceSizes = {3};
    lone.arrays.faceIndices = {0, 1, 2};
    const std::string where = "apex (" + std::to_string(apex[0]) + ", " + std::to_string(apex[1]) + ")";
    SurfaceMesh surface = intakeMesh(lone.arrays);
    prepareSurface(surface, {}, LayoutOptions{});
    EXPECT_EQ(surface.info.regionSplitFaces, 1u) << where;
    EXPECT_EQ(surface.mesh.n_faces(), 3u) << where;
    LayoutResult r = layoutOf(lone);
    ASSERT_TRUE(r.patches && r.field) << where << ": " << r.failure;
    // Poincare-Hopf for a disc: +4. The right triangle's field, held along its sides, is 45 degrees
    // off across two spokes (a tie of the turn), which had counted one way at both ends: 2.
    EXPECT_EQ(r.field->indexSum4, 4) << where;
    EXPECT_TRUE(r.patches->valid) << where;
    EXPECT_EQ(r.patches->patches, 3u) << where;
    EXPECT_EQ(r.patches->nonQuadPatches, 0u) << where;
    EXPECT_EQ(r.patches->uvFlipped, 0u) << where;
    EXPECT_NEAR(area(r.patches->mesh), apex[1] / 2, 1e-12) << where;
  }
}

// Low-poly models with their edges sharp by angle, whose faces are triangles bounded by creases
// (Blender's open 8-sided cone and its ico sphere of 1 subdivision, at 30 degrees): each facet needs
// one more quarter turn of index than its corners give and has no inner vertex. Before, the cone
// had no layout ("no perfect matching exists") and the icosahedron kept none of its creases (all 30
// let go, 13 patches). Where every region of a component is such a facet, each is split at its
// centroid: 3 quads per facet, every crease kept. Where it has other regions the facets stay whole
// (the creases are let go as needed): a triangular prism (2 facets of 5 regions), and the cone with
// a fanned cap, whose sides split gave Blender's 16 non-quad patches (valid with the creases let go).
TEST(PatchLayoutSuite, FacetsOfLowPolyModelsAreSplitIntoThreeQuadsEach) {
  Shape cone;
  cone.arrays.vertices.push_back({0, 0, 2});
  for (int k = 0; k < 8; ++k) cone.arrays.vertices.push_back({std::cos(M_PI * k / 4), std::sin(M_PI * k / 4), 0});
  for (int k = 0; k < 8; ++k) addTriangle(cone.arrays, 0, 1 + (k + 1) % 8, 1 + k);
  const MeshArrays icosahedron = readMeshFile(testData("icosahedron.obj"));
  for (const auto& [name, arrays, facets] :
       {std::tuple<const char*, MeshArrays, size_t>{"cone", cone.arrays, 8}, {"icosahedron", icosahedron, 20}}) {
    SCOPED_TRACE(name);
    SurfaceMesh surface = intakeMesh(arrays);
    const size_t edges = surface.mesh.n_edges();
    LayoutResult r = layoutWithSharpAngle(surface, 30);
    EXPECT_EQ(surface.info.regionSplitFaces, facets);
    ASSERT_TRUE(r.patches && r.features) << r.failure;
    EXPECT_TRUE(r.patches->valid) << r.invalidBecause;
    EXPECT_EQ(r.patches->patches, 3 * facets);
    EXPECT_EQ(r.patches->nonQuadPatches, 0u);
    EXPECT_EQ(r.patches->uvFlipped, 0u);
    EXPECT_FALSE(r.creasesLetGoKept);
    size_t featureEdges = 0;
    for (char f : r.features->isFeatureEdge) featureEdges += f;
    EXPECT_EQ(featureEdges, edges);  // every edge of the input: creases and the cone's rim
  }
  // A triangular prism: its two caps are such facets, but 2 of its 5 regions; left whole.
  Shape prism;
  for (double z : {0.0, 1.0})
    for (int k = 0; k < 3; ++k) prism.arrays.vertices.push_back({std::cos(2 * M_PI * k / 3), std::sin(2 * M_PI * k / 3), z});
  addTriangle(prism.arrays, 0, 2, 1);
  addTriangle(prism.arrays, 3, 4, 5);
  for (int k = 0; k < 3; ++k) {
    const int next = (k + 1) % 3;
    addTriangle(prism.arrays, k, next, 3 + next);
    addTriangle(prism.arrays, k, 3 + next, 3 + k);
  }
  SurfaceMesh prismSurface = intakeMesh(prism.arrays);
  LayoutOptions byAngle;
  byAngle.features.sharpAngleDeg = 30;
  prepareSurface(prismSurface, {}, byAngle);
  EXPECT_EQ(prismSurface.info.regionSplitFaces, 0u);
  Shape capped = cone;
  capped.arrays.vertices.push_back({0, 0, 0});
  for (int k = 0; k < 8; ++k) addTriangle(capped.arrays, 9, 1 + k, 1 + (k + 1) % 8);
  SurfaceMesh cappedSurface = intakeMesh(capped.arrays);
  prepareSurface(cappedSurface, {}, byAngle);
  EXPECT_EQ(cappedSurface.info.regionSplitFaces, 0u);  // (Blender's own: the add-on's primitives test)
}

// The layout of the disk whose creases meet at 15 and 30 degrees (CrossFieldSuite's
// CreaseLeavingAnotherAtASharpAngleGetsAQuadCorner): the collapsed sector had folded the
// parameterization (flipped triangles) and left a non-quad patch or no layout.
TEST(PatchLayoutSuite, CreasesMeetingAtASharpAngleGetAValidLayout) {
  for (int spoke : {1, 2, 4}) {
    LayoutResult r = layoutOf(makePolarDisk(24, 8, {0, spoke, 12}));
    ASSERT_TRUE(r.parameterization && r.patches) << "spoke " << spoke << ": " << r.failure;
    EXPECT_EQ(r.parameterization->flippedTriangles, 0u) << "spoke " << spoke;
    EXPECT_TRUE(r.patches->valid) << "spoke " << spoke;
    EXPECT_EQ(r.patches->nonQuadPatches, 0u) << "spoke " << spoke;
    EXPECT_EQ(r.patches->corners, 4 * r.patches->patches) << "spoke " << spoke;
    EXPECT_EQ(r.patches->uvFlipped, 0u) << "spoke " << spoke;
  }
}

// A cylinder whose end discs are fanned from rim vertices (as CAD exporters tessellate them): a cap
// triangle with its three vertices on one straight side of the rim had to collapse onto it. Without
// the midpoints of the cap's inner edges, 8 to 20 flipped triangles and 10 patches, not a valid
// layout. With them the field's quad corners lie inside the caps, and each cap is a disc inside a
// ring of 4 patches; the rims, closed creases without singularities, bound patches of their own
// (before, the ring's patches ran over the rim down the sides): 14 patches.
TEST(PatchLayoutSuite, CylinderWithFannedCapsGetsAValidLayoutBoundedByItsRims) {
  for (int segments : {16, 24, 48}) {
    const Shape cylinder = makeFannedCylinder(segments, 6, 1.0);
    LayoutResult r = layoutOf(cylinder);
    ASSERT_TRUE(r.parameterization && r.patches) << segments << ": " << r.failure;
    EXPECT_EQ(r.parameterization->flippedTriangles, 0u) << segments;
    EXPECT_TRUE(r.patches->valid) << segments;
    EXPECT_EQ(r.patches->featureLoops, 2u) << segments;
    EXPECT_EQ(r.patches->patches, 14u) << segments;
    EXPECT_EQ(r.patches->corners, 4 * r.patches->patches) << segments;
    EXPECT_EQ(sharpEdgesInsidePatches(*r.patches, 45), 0u) << segments;
    EXPECT_EQ(r.patches->uvFlipped, 0u) << segments;
    EXPECT_NEAR(area(r.patches->mesh), area(intakeMesh(cylinder.arrays).mesh), 1e-9) << segments;
    LayoutOptions whole;
    whole.splitFeatureEdges = false;
    LayoutResult unsplit = layoutOf(cylinder, true, whole);
    ASSERT_TRUE(unsplit.parameterization) << segments;
    EXPECT_GT(unsplit.parameterization->flippedTriangles, 0u) << segments << ": the split is what makes it valid";
  }
}

// The same cylinder with each cap fanned from a centre vertex: the field had only that vertex for the
// cap's +1 of index and made it a valence-0 singularity, no layout. With the cap's spokes split the
// cap holds four +1/4 singularities: with 32 segments a disc in five patches on each cap, four round
// the side.
TEST(PatchLayoutSuite, CapFannedFromItsCentreGetsRoomForItsSingularities) {
  for (int segments : {12, 32}) {
    const Shape cylinder = makeFannedCylinder(segments, 4, 1.0, 0.0, true);
    LayoutResult r = layoutOf(cylinder);
    ASSERT_TRUE(r.field && r.parameterization && r.patches) << segments << ": " << r.failure;
    for (const auto& singularity : r.field->singularities) EXPECT_LT(singularity.index4, 4) << segments;
    EXPECT_EQ(r.parameterization->flippedTriangles, 0u) << segments;
    EXPECT_TRUE(r.patches->valid) << segments;
    // (With 12 segments 24 patches: a 12-gon's four singularities can only sit on its spokes'
    // midpoints, half way out, and each cap takes 10 patches.)
    if (segments == 32) EXPECT_EQ(r.patches->patches, 14u);
    EXPECT_EQ(r.patches->corners, 4 * r.patches->patches) << segments;
    EXPECT_EQ(sharpEdgesInsidePatches(*r.patches, 45), 0u) << segments;
    EXPECT_EQ(r.patches->uvFlipped, 0u) << segments;
    // Without the region split (the feature split alone) the cap centre is a +4/4 singularity.
    SurfaceMesh surface = intakeMesh(cylinder.arrays);
    const std::vector<int> sharp = sharpEdgesToMeshEdges(surface, cylinder.sharpEdges);
    splitEdgesBetweenFeatures(surface, sharp, LayoutOptions{}.features);
    LayoutResult unsplit;
    runLayout(surface, sharp, LayoutOptions{}, Context{}, unsplit);
    ASSERT_TRUE(unsplit.field) << segments;
    size_t valenceZero = 0;
    for (const auto& singularity : unsplit.field->singularities) valenceZero += singularity.index4 >= 4;
    EXPECT_EQ(valenceZero, 2u) << segments << ": the region split is what makes room";
    EXPECT_FALSE(unsplit.patches && unsplit.patches->valid) << segments;
  }
}

// A crease loop that no singularity lies on (a barrel's sharp middle ring, and its rims: the quad
// corners are inside the caps, as on the cylinder above) is no edge of G. It used to run through
// the side patches; it is laid out as a curve of its own, which cuts each of them in two: the
// cylinder's 14 patches and 4 more, every sharp edge on a patch boundary.
TEST(PatchLayoutSuite, CreaseLoopWithoutSingularitiesBoundsPatches) {
  const Shape barrel = makeFannedCylinder(24, 8, 1.5, 0.3);
  LayoutResult r = layoutOf(barrel);
  ASSERT_TRUE(r.patches && r.separatrices) << r.failure;
  const PatchLayout& p = *r.patches;
  EXPECT_TRUE(p.valid);
  EXPECT_EQ(p.featureLoops, 3u);
  EXPECT_EQ(p.patches, 18u);
  EXPECT_EQ(p.corners, 4 * p.patches);
  EXPECT_EQ(p.uvFlipped, 0u);
  // Faces across the crease (normals apart by its 33 degrees) are in different patches.
  size_t sharp = 0;
  EXPECT_EQ(sharpEdgesInsidePatches(p, 20, &sharp), 0u);
  EXPECT_GT(sharp, 0u);
}

// Joint with its edges above 60 degrees sharp has 4 closed crease loops (hole rims). One of them
// crosses diagonal separatrices: taken, it gave distorted corners and an RSD of 15.6 %. It is left
// out; the other 3 bound patches: 90, RSD 4.9 % (the paper's 79, 7.3 %).
TEST(PatchLayoutSuite, CreaseLoopsThatWouldSkewCornersAreLeftOut) {
  const std::optional<SurfaceMesh> shared = sharedSurface("joint.obj");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  SurfaceMesh surface = *shared;
  const LayoutResult r = layoutWithSharpAngle(surface, 60);
  ASSERT_TRUE(r.patches && r.features && r.ports);
  EXPECT_TRUE(r.patches->valid);
  EXPECT_EQ(closedFeatureLoops(surface.mesh, *r.features, *r.ports).size(), 4u);
  EXPECT_GE(r.patches->featureLoops, 1u);
  EXPECT_LT(r.patches->featureLoops, 4u);
  EXPECT_EQ(r.patches->distortedCorners, 0u);
  EXPECT_LT(r.patches->rsdAnglesPercent, 7.32 + 3);
}

// When no perfect matching exists because singularities have wrong port counts (Spool's edges over
// 30 degrees marked sharp by the user, without the feature split: its rim-fanned caps fold), the
// fewest ports are left open and the rest matched: the layout is not valid, and the reason says so
// and what to do. (It was no layout.) The same creases found by the angle are let go where the
// corners fold, and that layout is valid.
TEST(PatchLayoutSuite, WrongPortCountsGiveALayoutWithPortsLeftOpenThatSaysWhatToDo) {
  const std::optional<SurfaceMesh> shared = sharedSurface("spool.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  LayoutOptions options;
  options.splitFeatureEdges = false;
  const std::vector<int> marked = edgesSharpByAngle(shared->mesh, 30);
  LayoutResult found;
  options.features.sharpAngleDeg = 30;
  runLayout(*shared, {}, options, Context{}, found);
  ASSERT_TRUE(found.patches && found.features);
  EXPECT_TRUE(found.patches->valid) << found.invalidBecause;
  EXPECT_TRUE(found.creasesLetGoKept);
  EXPECT_GT(found.features->letGo, 0u);
  LayoutResult r;
  options.features = {};
  runLayout(*shared, marked, options, Context{}, r);
  EXPECT_FALSE(r.creasesLetGoTried);
  ASSERT_TRUE(r.ports && r.graph && r.matching);
  EXPECT_GT(r.ports->countMismatches, 0u);
  EXPECT_TRUE(r.failure.empty()) << r.failure;
  ASSERT_TRUE(r.patches);
  EXPECT_FALSE(r.patches->valid);
  EXPECT_NE(r.matchingInfeasibleBecause.find("ports cannot all be matched"), std::string::npos);
  ASSERT_FALSE(r.portsLeftOpen.empty());
  MatchingGraph relaxed = r.graph->graph;
  for (int p : r.portsLeftOpen) relaxed.ports[size_t(p)].isVirtual = true;
  EXPECT_EQ(checkMatching(relaxed, r.matching->chosen), "");  // every other port matched once
  for (const char* part : {"left without a separatrix", "singularities have the wrong number of ports", "mark fewer edges sharp"})
    EXPECT_NE(r.invalidBecause.find(part), std::string::npos) << r.invalidBecause;
  // ... and where: the vertices with wrong port counts, the smallest first.
  ASSERT_EQ(r.ports->mismatchedVertices.size(), r.ports->countMismatches);
  const int first = *std::min_element(r.ports->mismatchedVertices.begin(), r.ports->mismatchedVertices.end());
  EXPECT_NE(r.invalidBecause.find("wrong number of ports (at vertices " + std::to_string(first)), std::string::npos)
      << r.invalidBecause;
}

// Creases the sharp angle marked, at corners the parameterization cannot follow, are let go when
// the layout is not valid with them; the user's own sharp edges never are.
TEST(PatchLayoutSuite, CreasesTheLayoutCannotFollowAreLetGoButNeverTheUsers) {
  const SurfaceMesh cube = intakeMesh(makeCube({4}).arrays);
  const std::vector<int> creases = edgesSharpByAngle(cube.mesh, 45);
  ASSERT_EQ(creases.size(), 48u);  // 12 cube edges of 4 segments
  FeatureOptions byAngle;
  byAngle.sharpAngleDeg = 45;
  byAngle.letGo = {creases[0], creases[1]};
  const Features some = detectFeatures(cube.mesh, {creases[1]}, byAngle);  // creases[1] marked by the user
  EXPECT_FALSE(some.isSharpEdge[size_t(creases[0])]);
  EXPECT_TRUE(some.isSharpEdge[size_t(creases[1])]);
  EXPECT_EQ(some.letGo, 1u);
  EXPECT_EQ(some.userSharp + some.angleSharp, 47u);
}

TEST(PatchLayoutSuite, ChassisNotchCornersAreLetGo) {
  // Chassis at 45 degrees: six notches 2 x 4 units deep whose 24 corners fold; with their creases
  // let go the layout is valid (measured: 48 edges, 490 patches).
  const std::optional<SurfaceMesh> shared = sharedSurface("chassis_upright.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  LayoutOptions options;
  options.timeLimit = 20;
  options.features.sharpAngleDeg = 45;
  SurfaceMesh surface = *shared;
  prepareSurface(surface, {}, options);
  LayoutResult r;
  runLayout(surface, {}, options, Context{}, r);
  ASSERT_TRUE(r.patches && r.features && r.ports);
  EXPECT_TRUE(r.patches->valid) << r.invalidBecause;
  EXPECT_TRUE(r.creasesLetGoTried);
  EXPECT_TRUE(r.creasesLetGoKept);
  EXPECT_GT(r.features->letGo, 0u);
  EXPECT_LE(r.features->letGo, 60u);  // the notches' creases, not the part's
  EXPECT_EQ(r.ports->countMismatches, 0u);
}

// Fandisk with every edge over 45 degrees sharp: the flip repairs leave two valence-5 rings that,
// every triangle positive, wrap 90 instead of 450 degrees; their ports came out as 1 instead of 5 and
// the layout had 8-corner patches. The winding repair gives them their cone back.
TEST(PatchLayoutSuite, RingsThatMissTheirConeAreMendedBeforeTheLayout) {
  const std::optional<SurfaceMesh> shared = sharedSurface("fandisk.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  SurfaceMesh surface = *shared;
  const LayoutResult r = layoutWithSharpAngle(surface, 45);
  ASSERT_TRUE(r.parameterization && r.ports && r.patches);
  EXPECT_GE(r.parameterization->windingRepairs, 1u);
  EXPECT_EQ(r.parameterization->windingDefects, 0u);
  EXPECT_EQ(r.parameterization->flippedAtSingularities, 0u);
  EXPECT_EQ(r.ports->countMismatches, 0u);
  EXPECT_TRUE(r.patches->valid);
  EXPECT_EQ(r.patches->nonQuadPatches, 0u);
  EXPECT_EQ(r.patches->corners, 4 * r.patches->patches);
}

// (Finer spheres, resolutions 8 and 10, used to report 3 "non-quad" patches: self-crossing
// separatrices, whose crossings the validation did not count as corners.)
TEST(PatchLayoutSuite, SphereAndFrameAreValidQuadLayouts) {
  for (const auto& [name, shape, sharp] : std::vector<std::tuple<std::string, Shape, bool>>{
           {"sphere", makeSphere(res(6)), false}, {"sphere8", makeSphere(res(8)), false}, {"sphere10", makeSphere(res(10)), false}, {"frame", makeFrame(res(3)), true}}) {
    LayoutResult r = layoutOf(shape, sharp);
    ASSERT_TRUE(r.patches) << name;
    EXPECT_TRUE(r.patches->valid) << name;
    EXPECT_EQ(r.patches->nonQuadPatches, 0u) << name;
    EXPECT_EQ(r.patches->corners, 4 * r.patches->patches) << name;
    EXPECT_EQ(r.patches->uvFlipped, 0u) << name;
    // The split keeps the surface: same area, and every new vertex lies on an input triangle.
    SurfaceMesh input = intakeMesh(shape.arrays);
    EXPECT_NEAR(area(r.patches->mesh), area(input.mesh), 1e-9 * area(input.mesh)) << name;
  }
}

// A triangulated torus has no singularity: one regular vertex gets 4 ports, and its isolines close
// only where the periods are axis-aligned, which a Poisson parameterization leaves them a little off
// (SpiralRuleStopsIsolinesBeforeLmax: they wind on until the spiral stop, no layout). With two of
// the cut arcs' translations held on the axes the torus is one patch, cut along two loops.
TEST(PatchLayoutSuite, TriangulatedTorusGetsAlignedPeriodsAndOnePatch) {
  for (const Shape& torus : {makeTorus(2.0, 0.7, res(8)), makeTorus(1.0, 0.25, res(10, true))}) {
    SurfaceMesh surface = intakeMesh(torus.arrays);
    const LayoutOptions options;
    prepareSurface(surface, {}, options);
    LayoutResult r;
    runLayout(surface, {}, options, Context{}, r);
    ASSERT_TRUE(r.patches) << r.failure;
    EXPECT_TRUE(r.patches->valid);
    EXPECT_EQ(r.patches->patches, 1u);
    EXPECT_EQ(r.patches->corners, 4u);
    EXPECT_EQ(r.patches->uvFlipped, 0u);
    const Parameterization& p = *r.parameterization;
    EXPECT_EQ(p.alignedPeriods, 2u);
    EXPECT_EQ(p.nonExactConstraints, 0u);
    EXPECT_EQ(p.flippedTriangles, 0u);
    size_t alongU = 0, alongV = 0;
    for (int h : p.arcHalfedge) {
      const GridUV& t = p.transition[h].translation;
      alongU += t[1] == 0 && t[0] != 0;
      alongV += t[0] == 0 && t[1] != 0;
    }
    EXPECT_GE(alongU, 1u);
    EXPECT_GE(alongV, 1u);
    // One rectangle for the whole torus: its u side is the mean circumference, so the inside is
    // stretched and the outside squeezed (radius R - r to R + r), which the distortion shows.
    EXPECT_GT(r.patches->uvDistortion.angleMean, 1.05);
    EXPECT_GT(r.patches->uvDistortion.areaMean, 1.05);
    EXPECT_LT(r.patches->uvDistortion.areaP95, 3.0);
    // The premise: solved without the held translations, the periods are off the axes.
    ParameterizationOptions free;
    const Parameterization unaligned =
        computeParameterization(surface.mesh, computeFaceFrames(surface.mesh), *r.features, *r.field, free, Context{});
    EXPECT_EQ(axisAlignedPeriods(surface.mesh, *r.field, *r.features, unaligned).size(), 2u);
    EXPECT_EQ(axisAlignedPeriods(surface.mesh, *r.field, *r.features, p).size(), 0u);  // aligned now
  }
}

// A faceted torus (every edge above 30 degrees sharp: rings of creases round the hole, closed and
// without junctions) has no singularity either. Its periods were held on the axes only without
// feature edges, so the isolines across the rings wound on and its forced vertex's two ports across
// them were left open (1 patch, not valid, at resolutions 6-12). The rings leave the period along
// them free: held too, each band between two rings is a patch, cut once across.
TEST(PatchLayoutSuite, FacetedTorusGetsAlignedPeriodsAndABandPerCreaseRing) {
  for (int resolution : {6, 10}) {
    SCOPED_TRACE(resolution);
    SurfaceMesh surface = intakeMesh(makeTorus(2.0, 0.7, res(resolution)).arrays);
    const LayoutResult r = layoutWithSharpAngle(surface, 30);
    ASSERT_TRUE(r.patches && r.features) << r.failure;
    EXPECT_TRUE(r.field->singularities.empty());
    EXPECT_EQ(r.parameterization->alignedPeriods, 2u);
    EXPECT_EQ(r.parameterization->nonExactConstraints, 0u);
    EXPECT_TRUE(r.patches->valid) << r.invalidBecause;
    // The rings: feature vertices have two feature edges each; the loops but the forced vertex's
    // are curves of their own, and each band between neighbouring rings is one patch.
    size_t featureEdges = 0;
    for (auto e : surface.mesh.edges()) featureEdges += r.features->isFeatureEdge[e.idx()];
    ASSERT_GT(featureEdges, 0u);
    EXPECT_EQ(r.patches->patches, r.patches->featureLoops + 1);
    EXPECT_GE(r.patches->patches, 3u);
    EXPECT_EQ(r.patches->corners, 4 * r.patches->patches);
    EXPECT_EQ(r.patches->uvFlipped, 0u);
  }
  // A noisy one, whose rings do not follow the torus's axes: the held periods fold the map (274
  // flipped triangles; no isoline traceable, no layout), so the free solve is kept (a layout with
  // its forced vertex's ports open, reported as not valid).
  SurfaceMesh noisy = intakeMesh(readMeshFile(testData("noisy_faceted_torus.obj")));
  const LayoutResult n = layoutWithSharpAngle(noisy, 45);
  ASSERT_TRUE(n.patches && n.parameterization) << n.failure;
  EXPECT_EQ(n.parameterization->alignedPeriods, 0u);
  EXPECT_LT(n.parameterization->flippedTriangles, 274u);
  EXPECT_EQ(n.patches->valid, n.invalidBecause.empty());
}

// A straight separatrix leaves a singularity by turning from its port towards the target; at a
// singularity the uv angles round the vertex do not sum to 360 degrees, so turning the wrong way
// (or all the way round) finds no start sector or a wrong one. No candidate may fail to start.
TEST(PatchLayoutSuite, EveryCandidateSeparatrixFindsItsStartSector) {
  for (const Shape& shape : {makeSphere(res(6)), makeFrame(res(4)), makeTorus(2.0, 0.7, res(10, true))}) {
    LayoutResult r = layoutOf(shape);
    ASSERT_TRUE(r.graph);
    EXPECT_EQ(r.untraceableBecause.count("no_start_sector"), 0u);
    EXPECT_EQ(r.untraceableBecause.count("guard"), 0u);
  }
  const std::string path = sharedMesh("rockerarm.obj");
  if (path.empty()) return;
  SurfaceMesh surface = intakeMesh(readMeshFile(path));
  LayoutOptions options;
  options.stopAfter = Stage::Graph;
  LayoutResult r;
  runLayout(surface, {}, options, Context{}, r);
  EXPECT_EQ(r.untraceableBecause.count("no_start_sector"), 0u);
  EXPECT_LT(r.untraceableCandidates * 20, r.graph->graph.edges.size());  // a few missed targets at most
}

// The candidate check runs beside the first matching solve: its verdicts are the ones the graph
// stage alone gives, no untraceable candidate is in the matching, and the stage's wall clock covers
// its sequential parts while the check's time overlaps them.
TEST(PatchLayoutSuite, CandidateCheckBesideTheFirstSolveGivesTheGraphStagesVerdicts) {
  struct Case {
    std::string name;
    SurfaceMesh surface;
    std::vector<int> sharp;
  };
  std::vector<Case> cases;
  cases.push_back({"sphere", intakeMesh(makeSphere(res(8)).arrays), {}});
  const Shape frame = makeFrame(res(4));
  cases.push_back({"frame", intakeMesh(frame.arrays), {}});
  cases.back().sharp = sharpEdgesToMeshEdges(cases.back().surface, frame.sharpEdges);
  const std::string path = sharedMesh("rockerarm.obj");  // 9 untraceable candidates
  if (!path.empty()) cases.push_back({"rockerarm", intakeMesh(readMeshFile(path)), {}});
  // Rotor: the first solve, made before the verdicts, chooses an untraceable candidate and is done again.
  const std::string rotor = sharedMesh("rotor.off");
  if (!rotor.empty()) cases.push_back({"rotor", intakeMesh(readMeshFile(rotor)), {}});
  size_t untraceable = 0;
  for (const auto& [name, surface, sharp] : cases) {
    LayoutOptions graphOnly;
    graphOnly.stopAfter = Stage::Graph;
    LayoutResult g, full;
    runLayout(surface, sharp, graphOnly, Context{}, g);
    runLayout(surface, sharp, LayoutOptions{}, Context{}, full);
    ASSERT_TRUE(full.matching && full.patches) << name;
    auto sorted = [](std::vector<int> v) { return std::sort(v.begin(), v.end()), v; };
    EXPECT_EQ(sorted(g.untraceableEdges), sorted(full.untraceableEdges)) << name;
    EXPECT_EQ(g.untraceableBecause, full.untraceableBecause) << name;
    untraceable += full.untraceableEdges.size();
    for (int e : full.untraceableEdges) {
      EXPECT_TRUE(full.graph->graph.edges[e].forbidden) << name;
      EXPECT_FALSE(std::binary_search(full.matching->chosen.begin(), full.matching->chosen.end(), e)) << name;
    }
    if (name == "rotor") {
      EXPECT_GE(full.matchingResolves, 1) << name;
      EXPECT_TRUE(full.patches->valid) << name;
      EXPECT_TRUE(full.separatrices->rejected.empty()) << name;
    }
    std::map<std::string, double> t(full.timings.begin(), full.timings.end());
    ASSERT_TRUE(t.count("layout_stage") && t.count("separatrix_check")) << name;
    const double sequential = t["graph"] + t["conflicts"] + t["matching"] + t["layout"];
    EXPECT_GE(t["layout_stage"], sequential - 1e-3) << name;
    EXPECT_LE(t["layout_stage"], sequential + t["separatrix_check"] + 0.05) << name;
    double wall = 0.0;  // the stages before the graph, then the layout stage's own clock
    for (const auto& [stage, seconds] : t)
      if (stage != "graph" && stage != "conflicts" && stage != "separatrix_check" && stage != "matching" &&
          stage != "layout")
        wall += seconds;
    EXPECT_NEAR(layoutStats(surface, full)["timings_s"]["total"].get<double>(), wall, 1e-9) << name;
  }
  if (!path.empty()) EXPECT_GT(untraceable, 0u);  // the check had something to find
}

// Seamless integer sizes: every quad patch gets integer side lengths >= 1; opposite sides share
// one, and so do the two sides of every patch boundary - measured on the UVs scaled by the sizes.
TEST(PatchLayoutSuite, SeamlessIntegerSizesAgreeAcrossEveryPatchSide) {
  for (const Shape& shape : {makeCube(res(4, true)), makeSphere(res(6)), makeFrame(res(4))}) {
    LayoutResult r = layoutOf(shape);
    ASSERT_TRUE(r.patches && r.patches->valid);
    const PatchLayout& p = *r.patches;
    const auto& mesh = p.mesh;
    // Per side: its length in the scaled UVs, and its integer length (u for sides 0 and 2, v for 1 and 3).
    std::vector<double> uvLength(4 * p.patches, 0.0);
    for (auto h : mesh.halfedges()) {
      const int side = p.sideOfHalfedge[h.idx()];
      if (side < 0) continue;
      const auto& size = p.patchSize[side / 4];
      const auto& a = p.patchUV[mesh.prev_halfedge_handle(h).idx()];
      const auto& b = p.patchUV[h.idx()];
      uvLength[side] += std::hypot((b[0] - a[0]) * size[0], (b[1] - a[1]) * size[1]);
    }
    for (size_t q = 0; q < p.patches; ++q) {
      ASSERT_GE(p.patchSize[q][0], 1);
      ASSERT_GE(p.patchSize[q][1], 1);
      for (int k = 0; k < 4; ++k) EXPECT_NEAR(uvLength[4 * q + k], p.patchSize[q][k % 2], 1e-6);
    }
    size_t shared = 0;
    for (auto h : mesh.halfedges()) {
      const int a = p.sideOfHalfedge[h.idx()], b = p.sideOfHalfedge[mesh.opposite_halfedge_handle(h).idx()];
      if (a < 0 || b < 0) continue;
      EXPECT_EQ(p.patchSize[a / 4][a % 2], p.patchSize[b / 4][b % 2]);
      ++shared;
    }
    EXPECT_GT(shared, 0u);
  }
}

// The field's first guidance does not give a valid layout on every mesh; the other is then tried and
// the better layout kept. Fertility (the 12k-vertex one) follows its smoothed copy first, whose
// layout has non-quad patches, and the surface's own curvature gives a valid one; Bob goes the other
// way. The stats say so, the caller's timings stay, the discarded run's time is in the total, and the
// progress names the second pass.
TEST(PatchLayoutSuite, OtherFieldGuidanceIsTriedWhenTheLayoutIsNotValid) {
  struct Case {
    const char* mesh;
    bool firstFollowsCopy;
  };
  size_t ran = 0;
  for (const Case& c : {Case{"fertility.off", true}, Case{"bob_tri.obj", false}}) {
    const std::string path = sharedMesh(c.mesh);
    if (path.empty()) continue;
    const SurfaceMesh surface = intakeMesh(readMeshFile(path));
    LayoutOptions options;
    options.timeLimit = 20;
    options.liftSpiralStop = false;  // the first guidance alone, without the other remedy
    LayoutResult first;
    options.field.guidance = c.firstFollowsCopy ? FieldGuidance::SmoothedCopy : FieldGuidance::Surface;
    runLayout(surface, {}, options, Context{}, first);
    ASSERT_TRUE(first.patches) << c.mesh;
    EXPECT_FALSE(first.patches->valid) << c.mesh << ": the first guidance alone (the reason for the retry)";
    {  // the stats name the separatrices round each bad patch: chosen edges of the matching
      const nlohmann::json badPatches = layoutStats(surface, first)["layout"]["bad_patches"];
      ASSERT_FALSE(badPatches.empty()) << c.mesh;
      const std::vector<int>& chosen = first.matching->chosen;
      for (const auto& bad : badPatches) {
        ASSERT_TRUE(bad.contains("separatrices")) << c.mesh;
        EXPECT_FALSE(bad["separatrices"].empty()) << c.mesh;
        for (int e : bad["separatrices"]) EXPECT_TRUE(std::binary_search(chosen.begin(), chosen.end(), e)) << c.mesh;
      }
    }

    LayoutResult result;
    result.timings.emplace_back("read", 0.5);
    options.field.guidance = FieldGuidance::Auto;
    std::vector<std::string> stages;
    Context context;
    context.progress = [&](const std::string& stage, double) { stages.push_back(stage); };
    runLayout(surface, {}, options, context, result);
    EXPECT_NE(std::find(stages.begin(), stages.end(), "field (other field guidance)"), stages.end()) << c.mesh;
    ASSERT_TRUE(result.field && result.patches) << c.mesh;
    EXPECT_TRUE(result.otherGuidanceTried) << c.mesh;
    EXPECT_TRUE(result.otherGuidanceKept) << c.mesh;
    EXPECT_EQ(result.field->followsSmoothedCopy, !c.firstFollowsCopy) << c.mesh;
    EXPECT_GT(result.field->curvatureDisagreementDeg, 0) << c.mesh;
    EXPECT_TRUE(result.patches->valid) << c.mesh;
    EXPECT_EQ(result.patches->corners, 4 * result.patches->patches) << c.mesh;
    const nlohmann::json stats = layoutStats(surface, result);
    EXPECT_EQ(stats["field"]["other_guidance_kept"], true) << c.mesh;
    EXPECT_EQ(stats["timings_s"]["read"], 0.5) << c.mesh;
    EXPECT_GT(stats["timings_s"]["other_guidance"].get<double>(), 0.0) << c.mesh;
    EXPECT_GE(stats["timings_s"]["total"].get<double>(),
              stats["timings_s"]["other_guidance"].get<double>() + stats["timings_s"]["field"].get<double>())
        << c.mesh;
    ++ran;
  }
  if (ran == 0) GTEST_SKIP() << "../shared/meshes not present";
}

// When the graph with the spiral stop has no conflict-free perfect matching (proven: on ABC 3, 47
// ports cannot all be matched), the graph is grown without it (every isoline to Lmax) and solved
// again; that layout is kept when it is better, and the stats say so.
TEST(PatchLayoutSuite, GraphIsGrownWithoutTheSpiralStopWhenItHasNoPerfectMatching) {
  const std::optional<SurfaceMesh> shared = sharedSurface("abc_00000003.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  const SurfaceMesh& surface = *shared;
  LayoutOptions options;
  options.timeLimit = 20;
  options.field.guidance = FieldGuidance::Surface;
  options.stopAfter = Stage::Matching;  // the lift is for the layout stage only: this shows the first graph
  LayoutResult first;
  runLayout(surface, {}, options, Context{}, first);
  ASSERT_TRUE(first.matching && first.graph);
  EXPECT_NE(first.matchingInfeasibleBecause.find("cannot all be matched"), std::string::npos);
  EXPECT_FALSE(first.portsLeftOpen.empty());  // its matching leaves the fewest ports open
  EXPECT_GT(first.graph->stoppedBySpiral, 0u);
  EXPECT_FALSE(first.spiralStopLifted);

  options.stopAfter = Stage::Layout;
  LayoutResult result;
  runLayout(surface, {}, options, Context{}, result);
  ASSERT_TRUE(result.patches && result.graph);
  EXPECT_TRUE(result.spiralStopLifted);
  EXPECT_TRUE(result.spiralStopLiftedKept);
  EXPECT_EQ(result.graph->stoppedBySpiral, 0u);
  EXPECT_GT(result.graph->graph.edges.size(), first.graph->graph.edges.size());
  EXPECT_TRUE(result.patches->valid);
  EXPECT_EQ(result.patches->nonQuadPatches, 0u);
  EXPECT_EQ(result.patches->corners, 4 * result.patches->patches);
  EXPECT_EQ(result.patches->uvFlipped, 0u);
  EXPECT_EQ(checkMatching(result.graph->graph, result.matching->chosen), "");
  const nlohmann::json stats = layoutStats(surface, result);
  EXPECT_EQ(stats["graph"]["spiral_stop_lifted_kept"], true);
  EXPECT_NE(stats["graph"]["spiral_stop_matching"].get<std::string>().find("cannot all be matched"), std::string::npos);
  EXPECT_GT(stats["timings_s"]["lifted_spiral_stop"].get<double>(), 0.0);
  // An alpha re-solve works on the kept (grown) graph.
  options.alpha = 10;
  solveLayout(surface, options, Context{}, result);
  ASSERT_TRUE(result.patches);
  EXPECT_TRUE(result.patches->valid);
}

// The remedies start only within LayoutOptions::kRemedyStartLimits time limits. The poked right
// triangle's layout is not valid (one patch with 3 corners), so at the default limit its run is
// tried again with its flips unfolded and with the other field guidance; at a limit of 1e-4 s the
// first run alone takes longer than the 2e-4 s, so neither starts, and the stats and the reason say
// so. (Bunny at a sharp angle of 20 degrees and a 10 s limit ran 16 whole runs in 4 minutes; 52 s now.)
TEST(PatchLayoutSuite, RemediesStartOnlyWithinTwiceTheTimeLimit) {
  SurfaceMesh surface = intakeMesh(readMeshFile(testData("poked_right_triangle.obj")));
  LayoutOptions options;
  prepareSurface(surface, {}, options);
  auto run = [&](double timeLimit, std::vector<std::string>& stages) {
    options.timeLimit = timeLimit;
    Context context;
    context.progress = [&](const std::string& stage, double) { stages.push_back(stage); };
    LayoutResult result;
    runLayout(surface, {}, options, context, result);
    return result;
  };
  std::vector<std::string> stagesInTime, stagesLate;
  const LayoutResult inTime = run(60, stagesInTime);
  ASSERT_TRUE(inTime.patches);
  EXPECT_FALSE(inTime.patches->valid);
  EXPECT_TRUE(inTime.otherGuidanceTried);
  EXPECT_TRUE(inTime.unfoldTried);
  EXPECT_TRUE(inTime.remediesNotStarted.empty());
  EXPECT_EQ(inTime.remedyStartDeadlineS, 120.0);
  EXPECT_NE(std::find(stagesInTime.begin(), stagesInTime.end(), "field (other field guidance)"), stagesInTime.end());
  EXPECT_EQ(inTime.invalidBecause.find("want of time"), std::string::npos) << inTime.invalidBecause;

  const LayoutResult late = run(1e-4, stagesLate);
  ASSERT_TRUE(late.patches);
  EXPECT_FALSE(late.patches->valid);
  EXPECT_FALSE(late.otherGuidanceTried);
  EXPECT_FALSE(late.unfoldTried);
  EXPECT_EQ(late.remediesNotStarted, (std::vector<std::string>{"flips unfolded", "other field guidance"}));
  for (const std::string& stage : stagesLate) EXPECT_EQ(stage.find('('), std::string::npos) << stage;
  EXPECT_NE(late.invalidBecause.find("not tried for want of time: flips unfolded, other field guidance (a remedy "
                                     "starts only within 2 x the time limit, 0.0002 s, of its run's start"),
            std::string::npos)
      << late.invalidBecause;
  const nlohmann::json stats = layoutStats(surface, late);
  EXPECT_EQ(stats["remedies"]["not_started_for_time"].size(), 2u);
  EXPECT_DOUBLE_EQ(stats["remedies"]["start_deadline_s"].get<double>(), 2e-4);
}

// A graph grown again (the spiral stop lifted, isolines to twice Lmax) starts its run's timings
// from the first run's: the stages before the graph, and every remedy's seconds after it (the runs
// it discarded), but not the first graph's own stage entries, which its own replace. Stop 47 found
// only three regrown graphs' names kept: a kept regrown graph lost a discarded unfolded run's and
// the creases' seconds (Sharp sphere at 30 degrees: a total of 54 s for a 70 s run). No mesh
// without ../shared takes that path, so the rule is checked here on its own.
TEST(PatchLayoutSuite, RegrownGraphKeepsEveryRemedysSeconds) {
  const Timings first = {{"read", 0.1},         {"field", 0.2},          {"parameterization", 0.3},
                         {"graph", 0.4},        {"conflicts", 0.05},     {"separatrix_check", 0.02},
                         {"matching", 0.6},     {"layout", 0.07},        {"layout_stage", 1.1},
                         {"unfolded_flips", 2}, {"other_guidance", 3},   {"creases_let_go", 4},
                         {"lifted_spiral_stop", 5}};
  const Timings expected = {{"read", 0.1},           {"field", 0.2},          {"parameterization", 0.3},
                            {"unfolded_flips", 2},   {"other_guidance", 3},   {"creases_let_go", 4},
                            {"lifted_spiral_stop", 5}};
  EXPECT_EQ(timingsCarriedToRegrownGraph(first), expected);
  // Without a graph entry (no graph was built) every entry is carried.
  const Timings noGraph(first.begin(), first.begin() + 3);
  EXPECT_EQ(timingsCarriedToRegrownGraph(noGraph), noGraph);
}

// Sword (quad-dominant, 58 singularities in the smoothed copy's field, which Automatic picks): a
// close 3-5 pair on the handle leaves a port with a single candidate, which conflicts with every
// candidate of another port, and the other guidance's graph has no perfect matching either. The
// first guidance's graph grown without the spiral stop gives the valid layout; the discarded
// runs' time stays counted.
TEST(PatchLayoutSuite, FirstGuidancesGraphIsGrownWhenNeitherGuidanceHasAPerfectMatching) {
  const std::optional<SurfaceMesh> shared = sharedSurface("sword_quad_dominant.obj");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  const SurfaceMesh& surface = *shared;
  LayoutOptions options;  // the CLI's defaults: Automatic, 60 s
  std::vector<std::string> stages;
  Context context;
  context.progress = [&](const std::string& stage, double) { stages.push_back(stage); };
  LayoutResult result;
  runLayout(surface, {}, options, context, result);
  ASSERT_TRUE(result.field && result.patches && result.graph);
  EXPECT_TRUE(result.field->followsSmoothedCopy);
  EXPECT_TRUE(result.otherGuidanceTried);
  EXPECT_FALSE(result.otherGuidanceKept);
  EXPECT_TRUE(result.spiralStopLifted);
  EXPECT_TRUE(result.spiralStopLiftedKept);
  EXPECT_NE(result.spiralStopMatching.find("no conflict-free perfect matching exists"), std::string::npos)
      << result.spiralStopMatching;
  EXPECT_EQ(result.graph->stoppedBySpiral, 0u);
  EXPECT_TRUE(result.patches->valid);
  EXPECT_EQ(result.patches->corners, 4 * result.patches->patches);
  EXPECT_EQ(result.patches->uvFlipped, 0u);
  EXPECT_NE(std::find(stages.begin(), stages.end(), "graph (other field guidance)"), stages.end());
  EXPECT_NE(std::find(stages.begin(), stages.end(), "graph (without the spiral stop)"), stages.end());
  const nlohmann::json stats = layoutStats(surface, result);
  const double discarded = stats["timings_s"]["other_guidance"].get<double>() +
                           stats["timings_s"]["lifted_spiral_stop"].get<double>();
  EXPECT_GT(stats["timings_s"]["other_guidance"].get<double>(), 0.0);
  EXPECT_GT(stats["timings_s"]["lifted_spiral_stop"].get<double>(), 0.0);
  EXPECT_GE(stats["timings_s"]["total"].get<double>(), discarded + stats["timings_s"]["layout_stage"].get<double>());
}

// Elk (shared, 3290 triangles): Automatic follows the smoothed copy, whose graph has no
// conflict-free perfect matching; the surface's field gives a valid layout. The first guidance's
// graph grown without the spiral stop is tried too, and its valid layout kept because its matching
// objective (the total separatrix length) is lower than the surface's.
TEST(PatchLayoutSuite, GrownGraphIsKeptOverTheOtherGuidanceWhenItsLayoutIsShorter) {
  const std::optional<SurfaceMesh> shared = sharedSurface("elk.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  const LayoutResult own = layoutWithGuidance(*shared, FieldGuidance::Surface);
  ASSERT_TRUE(own.patches && own.matching);
  EXPECT_TRUE(own.patches->valid);
  EXPECT_FALSE(own.spiralStopLifted);  // its graph has a perfect matching: nothing to lift

  const LayoutResult result = layoutWithGuidance(*shared, FieldGuidance::Auto);
  ASSERT_TRUE(result.field && result.patches && result.matching);
  EXPECT_TRUE(result.field->followsSmoothedCopy);
  EXPECT_TRUE(result.otherGuidanceTried);
  EXPECT_FALSE(result.otherGuidanceKept);
  EXPECT_TRUE(result.spiralStopLiftedKept);
  expectValidAndShorter(result, own);
}

// Hand closed (shared) with its vertices and faces in another order (seed 2) and mirrored: neither
// guidance's graph with the spiral stop has a conflict-free perfect matching. The first's (the
// smoothed copy's) grown without the stop is valid; the other's (the surface's) layout, invalid with
// its conflicts relaxed, has fewer patches than that, so its graph is grown too, and its shorter
// valid layout kept. Before, the other's graph was grown only when the first's grown one was not
// valid (this order: 364 patches, now 136; the file's order, whose surface graph has a conflict-free
// matching, 115).
TEST(PatchLayoutSuite, OtherGuidancesGraphIsGrownWhenItsRelaxedLayoutIsShorter) {
  const std::string path = sharedMesh("hand_closed.obj");
  if (path.empty()) GTEST_SKIP() << "../shared/meshes not present";
  const SurfaceMesh surface = intakeMesh(mirrored(reordered(readMeshFile(path), 2)));
  const LayoutResult first = layoutWithGuidance(surface, FieldGuidance::SmoothedCopy);
  ASSERT_TRUE(first.patches && first.matching);
  EXPECT_TRUE(first.spiralStopLiftedKept);
  EXPECT_TRUE(first.patches->valid);

  const LayoutResult result = layoutWithGuidance(surface, FieldGuidance::Auto);
  ASSERT_TRUE(result.field && result.patches && result.matching);
  EXPECT_FALSE(result.field->followsSmoothedCopy);  // the other guidance's layout, kept
  EXPECT_TRUE(result.otherGuidanceKept);
  EXPECT_TRUE(result.spiralStopLiftedKept);
  expectValidAndShorter(result, first);
  std::cout << "first guidance grown: " << first.patches->patches << " patches; kept: " << result.patches->patches << "\n";
}

// A layout that is not valid, from a map with flipped triangles beside its singularities but
// outside their 1-rings, is run again with those unfolded (unfoldAnywhere). Fandisk 7k at 45
// degrees in this order (shared): 28 flipped triangles and 5-corner patches before, not valid.
TEST(PatchLayoutSuite, FlipsBesideSingularitiesAreUnfoldedWhenTheLayoutIsNotValid) {
  const std::string path = sharedMesh("fandisk_7k.off");
  if (path.empty()) GTEST_SKIP() << "../shared/meshes not present";
  SurfaceMesh surface = intakeMesh(reordered(readMeshFile(path), 7));
  const LayoutResult result = layoutWithSharpAngle(surface, 45);
  ASSERT_TRUE(result.patches && result.parameterization);
  EXPECT_TRUE(result.unfoldTried);
  EXPECT_TRUE(result.unfoldKept);
  EXPECT_TRUE(result.patches->valid);
  EXPECT_EQ(result.patches->corners, 4 * result.patches->patches);
  EXPECT_EQ(result.patches->uvFlipped, 0u);
}

// Mech holes shark (shared; 116 singularities, 2,936 patches): with cliques of conflicts alone, CBC's
// repaired blossom start and short search found no conflict-free perfect matching, and the local
// search beside it had to (8 s in all). With the ports in the cliques, the linear relaxation is
// integral after a few rounds of rows (0.4 s): no integer-program round at all. (The local search's
// path is Cheese's test below.)
TEST(PatchLayoutSuite, PortCliquesMakeMechsRelaxationIntegral) {
  const std::optional<SurfaceMesh> shared = sharedSurface("mech_holes_shark.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  LayoutOptions options;
  options.timeLimit = 20;
  SurfaceMesh surface = *shared;
  prepareSurface(surface, {}, options);  // as the CLI: its holes' rims get their midpoints
  LayoutResult result;
  runLayout(surface, {}, options, Context{}, result);
  ASSERT_TRUE(result.patches && result.graph && result.matching);
  EXPECT_EQ(result.matching->status, MatchingStatus::Optimal);
  EXPECT_EQ(result.matching->rounds, 0) << result.matching->message;
  EXPECT_FALSE(result.matching->localSearchFound);
  EXPECT_FALSE(result.conflictsRelaxed);
  EXPECT_EQ(checkMatching(result.graph->graph, result.matching->chosen), "");
  EXPECT_NEAR(result.matching->objective, result.matching->lowerBound, 1e-6);
  EXPECT_TRUE(result.patches->valid);
  EXPECT_EQ(result.patches->nonQuadPatches, 0u);
  EXPECT_EQ(result.patches->corners, 4 * result.patches->patches);
  EXPECT_EQ(result.patches->uvFlipped, 0u);
}

// Mech holes shark with its creases above 45 degrees: the parameterization folds round four
// singularities at the crease corners, their ports come out wrong and the graph has no perfect
// matching. The fewest ports are left open, the rest matched: a layout, reported as not valid, with
// the reason (it was "no layout" before).
TEST(PatchLayoutSuite, PortsLeftOpenGiveALayoutWhereNoPerfectMatchingExists) {
  const std::optional<SurfaceMesh> shared = sharedSurface("mech_holes_shark.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  LayoutOptions options;
  options.timeLimit = 20;
  // The edges over 45 degrees, marked by the user: found by the angle, the creases at the folded
  // corners are let go and the layout is valid (the remedy after all others).
  const std::vector<int> marked = edgesSharpByAngle(shared->mesh, 45);
  SurfaceMesh surface = *shared;
  prepareSurface(surface, marked, options);
  LayoutResult result;
  runLayout(surface, marked, options, Context{}, result);
  EXPECT_FALSE(result.creasesLetGoTried);
  ASSERT_TRUE(result.failure.empty()) << result.failure;
  ASSERT_TRUE(result.patches && result.graph && result.matching && result.ports && result.field);
  EXPECT_GT(result.ports->countMismatches, 0u);
  // The field's corner repairs, tried in halves: all 17 bad sectors at once gave a crease junction
  // index +3/4 and were all refused (17 singularities with wrong ports); now 14 are mended (4 wrong).
  EXPECT_GT(result.field->repairedBoundaryCorners + result.field->repairedSharpCorners, 0u);
  EXPECT_LT(result.ports->countMismatches, 10u);
  ASSERT_FALSE(result.portsLeftOpen.empty());
  EXPECT_LE(result.portsLeftOpen.size(), 12u);
  // Perfect on every other port: with the open ones virtual, the matching passes the check.
  MatchingGraph relaxed = result.graph->graph;
  for (int p : result.portsLeftOpen) relaxed.ports[size_t(p)].isVirtual = true;
  EXPECT_EQ(checkMatching(relaxed, result.matching->chosen), "");
  EXPECT_FALSE(result.patches->valid);
  EXPECT_GT(result.patches->nonQuadPatches, 0u);
  EXPECT_LT(result.patches->nonQuadPatches, result.patches->patches / 20);
  EXPECT_NE(result.invalidBecause.find("left without a separatrix"), std::string::npos) << result.invalidBecause;
  EXPECT_NE(result.invalidBecause.find("mark fewer edges sharp"), std::string::npos) << result.invalidBecause;
  const nlohmann::json stats = layoutStats(surface, result);
  EXPECT_EQ(stats["matching"]["ports_left_open"], result.portsLeftOpen.size());
  EXPECT_EQ(stats["layout"]["invalid_because"], result.invalidBecause);
  // An alpha re-solve (the add-on's redo panel) leaves ports open on the same graph, and going back
  // to an alpha solved before restores its layout with its reason.
  const std::string reason = result.invalidBecause;
  const size_t patches = result.patches->patches;
  const bool reusable = result.matching->status == MatchingStatus::Optimal;
  options.alpha = 10;
  solveLayout(surface, options, Context{}, result);
  ASSERT_TRUE(result.patches);
  EXPECT_FALSE(result.portsLeftOpen.empty());
  EXPECT_FALSE(result.invalidBecause.empty());
  options.alpha = 5;
  solveLayout(surface, options, Context{}, result);
  ASSERT_TRUE(result.patches);
  EXPECT_EQ(result.reusedSolve, reusable);
  if (reusable) {
    EXPECT_EQ(result.patches->patches, patches);
    EXPECT_EQ(result.invalidBecause, reason);
  }
}

// The split's triangles go into OpenMesh only as one manifold mesh: the Debian library keeps its
// assertions, and add_face aborted the run on a set that was not one.
TEST(PatchLayoutSuite, SplitTrianglesThatAreNotOneManifoldMeshAreLeftOut) {
  // A square of four triangles round vertex 0 (corners 1-4): all kept.
  std::vector<std::array<int, 3>> fan{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 1}};
  EXPECT_EQ(manifoldTriangles(fan, 5), std::vector<char>(4, 1));
  // The first again: both copies left out (a directed edge twice); the open fan left is kept.
  std::vector<std::array<int, 3>> twice = fan;
  twice.push_back(fan[0]);
  EXPECT_EQ(manifoldTriangles(twice, 5), (std::vector<char>{0, 1, 1, 1, 0}));
  // A repeated vertex, a vertex out of range: left out.
  std::vector<std::array<int, 3>> broken = fan;
  broken.push_back({1, 1, 2});
  broken.push_back({0, 1, 7});
  EXPECT_EQ(manifoldTriangles(broken, 5), (std::vector<char>{1, 1, 1, 1, 0, 0}));
  // A bowtie at vertex 0: a fan of two and one of one; the smaller is left out.
  const std::vector<std::array<int, 3>> bowtie{{0, 1, 2}, {0, 2, 3}, {0, 4, 5}};
  EXPECT_EQ(manifoldTriangles(bowtie, 6), (std::vector<char>{1, 1, 0}));
  // What is kept goes into OpenMesh.
  for (const auto& set : {twice, broken, bowtie}) {
    TriMesh mesh;
    for (int v = 0; v < 8; ++v) mesh.add_vertex(Vec3(v, v * v, 0));
    const std::vector<char> keep = manifoldTriangles(set, 8);
    for (size_t t = 0; t < set.size(); ++t)
      if (keep[t])
        EXPECT_TRUE(mesh.add_face(OpenMesh::VertexHandle(set[t][0]), OpenMesh::VertexHandle(set[t][1]),
                                 OpenMesh::VertexHandle(set[t][2])).is_valid());
  }
  // The mesh whose remedy's split aborted: a layout, reported as it is.
  SurfaceMesh surface = intakeMesh(readMeshFile(testData("far_noisy_sphere.obj")));
  const LayoutResult result = layoutWithSharpAngle(surface, 60);
  ASSERT_TRUE(result.patches) << result.failure;
  EXPECT_EQ(result.patches->valid, result.invalidBecause.empty()) << result.invalidBecause;
  const nlohmann::json stats = layoutStats(surface, result);
  EXPECT_EQ(stats["layout"]["split_triangles_left_out"], result.patches->splitTrianglesLeftOut);
}

// The remedies solve with what is left of the time limit. An alpha re-solve going back to the
// alpha of a run whose layout came from one takes that layout again (the add-on's redo panel): ABC 3
// keeps its graph grown without the spiral stop, Bob the other field guidance. Before, the kept
// solve was filed under the remedy's limit and only found when the first run was kept, so the
// re-solve went back to the matching instead (Mech at 45 degrees under load: 2005 patches against
// 2049).
TEST(PatchLayoutSuite, GoingBackToAnAlphaFindsTheSolveOfTheRemedyKept) {
  for (const char* name : {"abc_00000003.off", "bob_tri.obj"}) {
    SCOPED_TRACE(name);
    const std::optional<SurfaceMesh> shared = sharedSurface(name);
    if (!shared) GTEST_SKIP() << "../shared/meshes not present";
    LayoutOptions options;
    options.timeLimit = 20;
    SurfaceMesh surface = *shared;
    prepareSurface(surface, {}, options);
    LayoutResult result;
    runLayout(surface, {}, options, Context{}, result);
    ASSERT_TRUE(result.patches && result.matching);
    EXPECT_TRUE(result.patches->valid);
    EXPECT_TRUE(result.spiralStopLiftedKept || result.otherGuidanceKept);
    ASSERT_EQ(result.matching->status, MatchingStatus::Optimal) << result.matching->message;
    const size_t patches = result.patches->patches;
    const std::vector<int> chosen = result.matching->chosen;
    options.alpha = 20;
    solveLayout(surface, options, Context{}, result);
    ASSERT_TRUE(result.patches && result.matching);
    EXPECT_FALSE(result.reusedSolve);  // (Bob's matching at 20 is the same as at 5, ABC 3's is not)
    options.alpha = 5;
    solveLayout(surface, options, Context{}, result);
    ASSERT_TRUE(result.patches && result.matching);
    EXPECT_TRUE(result.reusedSolve);
    EXPECT_EQ(result.matching->chosen, chosen);
    EXPECT_EQ(result.patches->patches, patches);
  }
}

// Cheese (genus 133, about 2100 singularities on the smoothed copy's field): the Lagrangian
// heuristic's best matchings violate 70-110 conflict pairs, and the local search from one needs about
// 2.5 s, gaining all the way, to a conflict-free matching. Cut at 1 s a search, it found none in 60 s
// (85 pairs left violated, 315 non-quad patches). The limit is 60 s: on a quiet VM 20 s suffice, but
// on a busy one (its graph stage 7 s instead of 4) 20 s did not.
TEST(PatchLayoutSuite, LocalSearchGoesOnWhileItGains) {
  const std::optional<SurfaceMesh> shared = sharedSurface("cheese_genus133.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  LayoutOptions options;
  options.timeLimit = 60;
  options.field.guidance = FieldGuidance::SmoothedCopy;  // as auto picks for it, without the second run
  LayoutResult result;
  runLayout(*shared, {}, options, Context{}, result);
  ASSERT_TRUE(result.patches && result.graph && result.matching);
  EXPECT_GT(result.field->singularities.size(), 1000u);
  // Found by the local search, or by a re-solve from its matching (when that has one of the 64
  // candidates the separatrix check finds untraceable, which it may, as the check runs beside it).
  EXPECT_TRUE(result.matching->localSearchFound || result.matchingResolves > 0) << result.matching->message;
  EXPECT_FALSE(result.conflictsRelaxed);
  EXPECT_EQ(checkMatching(result.graph->graph, result.matching->chosen), "");
  EXPECT_TRUE(result.patches->valid);
  EXPECT_EQ(result.patches->nonQuadPatches, 0u);
  EXPECT_EQ(result.patches->corners, 4 * result.patches->patches);
  EXPECT_EQ(result.patches->uvFlipped, 0u);
}

// A cancel while CBC and the local search beside it run (Cheese's matching, which runs for half a
// minute; 3 s in, past the quick search) stops both promptly: the run throws CancelledError instead of
// going on to the end.
TEST(PatchLayoutSuite, CancelStopsTheMatchingAndTheLocalSearchBesideIt) {
  const std::optional<SurfaceMesh> shared = sharedSurface("cheese_genus133.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  LayoutOptions options;
  options.timeLimit = 60;
  options.field.guidance = FieldGuidance::SmoothedCopy;
  std::atomic<bool> cancel{false}, inMatching{false};
  Context context;
  context.cancel = &cancel;
  context.progress = [&](const std::string& stage, double fraction) {
    if (stage == "graph" && fraction >= 0.6) inMatching = true;  // the graph is done: the matching starts
  };
  std::chrono::steady_clock::time_point cancelledAt;
  std::thread canceller([&] {
    const auto start = std::chrono::steady_clock::now();
    while (!inMatching && std::chrono::steady_clock::now() - start < std::chrono::seconds(120))
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::seconds(3));  // past the quick search: the local search runs
    cancelledAt = std::chrono::steady_clock::now();
    cancel = true;
  });
  LayoutResult result;
  EXPECT_THROW(runLayout(*shared, {}, options, context, result), CancelledError);
  const auto thrownAt = std::chrono::steady_clock::now();
  canceller.join();
  EXPECT_TRUE(inMatching);
  EXPECT_LT(std::chrono::duration<double>(thrownAt - cancelledAt).count(), 3.0);  // the matching has 60 s
}

// Block (shared) with its edges above 45 degrees sharp: with every isoline grown to Lmax (3 diagonals,
// also without the spiral stop) the linear relaxation of the matching is infeasible, provably no
// conflict-free perfect matching. Its creases' partners lie further along them: the graph is grown once
// more with isolines to twice Lmax, and that layout is valid: pure quads, but over a thousand of them,
// many thin (the long isolines wrap round the cylinders), and one sliver of the split with a flipped
// UV triangle, which uv_flipped reports.
TEST(PatchLayoutSuite, LongerIsolinesWhenEvenTheGraphWithoutSpiralStopHasNoMatching) {
  std::optional<SurfaceMesh> shared = sharedSurface("block.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  LayoutResult r = layoutWithSharpAngle(*shared, 45);
  ASSERT_TRUE(r.patches) << r.failure;
  EXPECT_TRUE(r.spiralStopLifted);
  EXPECT_TRUE(r.isolinesLengthened);
  EXPECT_TRUE(r.isolinesLengthenedKept);
  EXPECT_NE(r.lengthenedBecause.find("linear relaxation is infeasible"), std::string::npos) << r.lengthenedBecause;
  EXPECT_TRUE(r.patches->valid) << r.invalidBecause;
  EXPECT_EQ(r.patches->nonQuadPatches, 0u);
  EXPECT_EQ(r.patches->corners, 4 * r.patches->patches);
  EXPECT_LT(r.patches->uvFlipped, 10u);
}

// Wheel with every edge above 30 degrees sharp (14,169 of its 83,835 edges, a tessellation's): the
// system couples densely (a corner depends on hundreds of unknowns: the energy would need 2e9 terms,
// 36 GB) and is refused up front; with the edges between sharp vertices split, the exact elimination
// of the feature rows on the 1/16 grid cannot keep them all (chains of forced rotation centres), and
// on the 1/1024 grid they couple as densely (3e9 terms). Both were internal failures (an OOM kill,
// exit 4); both are input errors that say what to do.
// A cube with one vertex pulled 100 times its size out (a needle), at 60 degrees: the needle's tip,
// its angle sum nearly 0, is a cone of the combed field that the field's index rounding does not
// see. The cut graph retracted the edge across which the combing jumps there, and the rotation then
// changed along the arc through its other end: an internal error (exit 4). That edge stays in the
// cut now, and the layout is valid (19 patches).
TEST(PatchLayoutSuite, ANeedlesTipKeepsTheCutEdgeItsCombingJumpsAcross) {
  Shape cube = makeCube(res(4));
  int moved = 0;
  for (auto& p : cube.arrays.vertices)
    if (std::abs(p[0] - 0.75) + std::abs(p[1] - 0.75) + std::abs(p[2]) < 1e-12) {
      p[0] += 100;
      ++moved;
    }
  ASSERT_EQ(moved, 1);
  SurfaceMesh surface = intakeMesh(cube.arrays);
  LayoutResult r;
  ASSERT_NO_THROW(r = layoutWithSharpAngle(surface, 60));
  ASSERT_TRUE(r.parameterization && r.patches) << r.failure;
  EXPECT_EQ(r.parameterization->maxTransitionError, 0.0);
  EXPECT_TRUE(r.patches->valid) << r.invalidBecause;
}

TEST(PatchLayoutSuite, TooManySharpEdgesForAnExactParameterizationIsAnInputError) {
  const std::optional<SurfaceMesh> shared = sharedSurface("wheel.off");
  if (!shared) GTEST_SKIP() << "../shared/meshes not present";
  LayoutOptions options;
  options.features.sharpAngleDeg = 30;
  options.stopAfter = Stage::Parameterization;
  LayoutResult result;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_INPUT_ERROR(runLayout(*shared, {}, options, Context{}, result), "too densely ");  // ... mark fewer edges sharp
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 30.0);
  SurfaceMesh split = *shared;
  splitEdgesBetweenFeatures(split, {}, options.features);
  EXPECT_GT(split.info.featureSplitEdges, 0u);
  // (On the 1/16 grid its rows were not all exact; on the finer one they are, and far too dense.)
  EXPECT_INPUT_ERROR(runLayout(split, {}, options, Context{}, result), "mark fewer edges sharp");
  // With its short regions split too (as prepareSurface does): refused as well.
  SurfaceMesh prepared = *shared;
  prepareSurface(prepared, {}, options);
  EXPECT_GT(prepared.info.regionSplitEdges, 0u);
  EXPECT_INPUT_ERROR(runLayout(prepared, {}, options, Context{}, result), "mark fewer edges sharp");
}
