#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <set>

#include "quadmatch/cross_field.h"
#include "quadmatch/intake.h"
#include "quadmatch/pipeline.h"
#include "quadmatch/shapes.h"
#include "test_helpers.h"

using namespace quadmatch;

namespace {

struct FieldRun {
  SurfaceMesh surface;
  Features features;
  FaceFrames frames;
  CrossField field;
};

FieldRun runField(const Shape& shape, bool useSharp = true, CrossFieldOptions options = {}) {
  FieldRun r;
  r.surface = intakeMesh(shape.arrays);
  std::vector<int> sharp;
  if (useSharp) sharp = sharpEdgesToMeshEdges(r.surface, shape.sharpEdges);
  r.features = detectFeatures(r.surface.mesh, sharp, {});
  r.frames = computeFaceFrames(r.surface.mesh);
  r.field = computeCrossField(r.surface.mesh, r.frames, r.features, options, Context{});
  return r;
}

std::set<std::pair<int, int>> singularSet(const CrossField& field) {
  std::set<std::pair<int, int>> s;
  for (const auto& x : field.singularities) s.insert({x.vertex, x.index4});
  return s;
}


/// A sphere with noise of half an edge length on every vertex (a scan's: its field follows the
/// smoothed copy).
Shape noisySphere() {
  const int n = 16;
  Shape noisy = makeSphere(res(n));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double edge = 2.0 / n * 0.6;  // about the sphere's mean edge length
  for (auto& p : noisy.arrays.vertices) {
    const double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    const double s = 1.0 + 0.5 * edge * u(rng) / r;
    p = {p[0] * s, p[1] * s, p[2] * s};
  }
  return noisy;
}

/// A scan-like sphere: noise of 0.3 edge lengths on every vertex (the field follows its smoothed
/// copy), and every 61st vertex pushed out 2.5 or in 1.5 edge lengths in turn (spikes and pits).
Shape spikySphere(int& pushed) {
  const int n = 24;
  Shape spiky = makeSphere(res(n));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double edge = 2.0 / n * 0.6;  // about the mean edge length
  pushed = 0;
  for (size_t i = 0; i < spiky.arrays.vertices.size(); ++i) {
    auto& p = spiky.arrays.vertices[i];
    const double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    double s = 1.0 + 0.3 * edge * u(rng) / r;
    if (i % 61 == 5) s += (pushed++ % 2 ? -1.5 : 2.5) * edge / r;
    p = {p[0] * s, p[1] * s, p[2] * s};
  }
  return spiky;
}

}  // namespace

TEST(CrossFieldSuite, PoincareHopfOnAnalyticMeshes) {
  ShapeOptions jittered = res(7);
  jittered.jitter = 0.3;
  ShapeOptions diagonals = res(5);
  diagonals.randomDiagonals = true;
  const std::vector<std::pair<const char*, Shape>> shapes = {
      {"cube", makeCube(res(5))},       {"cube-random-diagonals", makeCube(diagonals)},
      {"sphere", makeSphere(res(6))},   {"torus", makeTorus(2.0, 0.7, res(8))},
      {"frame", makeFrame(res(3))},     {"square", makeSquare(res(6))},
      {"square-jittered", makeSquare(jittered)}, {"lshape", makeLShape(res(4))}};
  for (const auto& [name, shape] : shapes) {
    for (bool useSharp : {true, false}) {
      FieldRun r = runField(shape, useSharp);
      EXPECT_EQ(r.field.indexSum4, 4 * r.surface.info.eulerCharacteristic) << name << " sharp=" << useSharp;
      EXPECT_LT(r.field.maxIndexResidual, 1e-6) << name;
    }
  }
}

// A flat strip whose top rim is a comb of one-cell teeth (a jagged rim, as a scan's hole has): every
// tooth gives two convex corners and every gap two concave ones, pairs of opposite corners two edges
// apart. The plain strip and the L-shape (its concave corner far from the convex ones) have none.
TEST(CrossFieldSuite, JaggedRimsAreFoundByTheirStepsOfOppositeCorners) {
  const int width = 12, height = 3;  // cells; teeth on the even columns of row `height`
  Shape comb;
  auto vertex = [&](int i, int j) { return j * (width + 1) + i; };
  for (int j = 0; j <= height + 1; ++j)
    for (int i = 0; i <= width; ++i) comb.arrays.vertices.push_back({double(i), double(j), 0.0});
  for (int j = 0; j <= height; ++j)
    for (int i = 0; i < width; ++i) {
      if (j == height && i % 2 == 1) continue;  // a gap between two teeth
      const int a = vertex(i, j), b = vertex(i + 1, j), c = vertex(i + 1, j + 1), d = vertex(i, j + 1);
      for (int t : {a, b, c, a, c, d}) comb.arrays.faceIndices.push_back(t);
      comb.arrays.faceSizes.insert(comb.arrays.faceSizes.end(), {3, 3});
    }
  FieldRun r = runField(comb);
  const RimSteps steps = findRimSteps(r.surface.mesh, r.field.index4);
  EXPECT_EQ(steps.jaggedLoops, 1u);
  // 6 teeth (columns 0, 2, ..., 10; column 11 is a gap): their 12 convex corners, the 11 concave ones
  // at their feet, the strip's 3 other convex corners; every concave one pairs with a convex one.
  EXPECT_EQ(steps.corners, 26u);
  EXPECT_EQ(steps.stepPairs, 11u);
  for (const Shape& plain : {makeSquare(res(4)), makeLShape(res(4))}) {
    FieldRun p = runField(plain);
    const RimSteps none = findRimSteps(p.surface.mesh, p.field.index4);
    EXPECT_EQ(none.jaggedLoops, 0u);
    EXPECT_EQ(none.stepPairs, 0u);
  }
}

TEST(CrossFieldSuite, CubeWithSharpEdgesHasEightCornerSingularities) {
  Shape cube = makeCube(res(4));
  FieldRun r = runField(cube);
  ASSERT_EQ(r.field.singularities.size(), 8u);
  for (const auto& s : r.field.singularities) {
    EXPECT_EQ(s.index4, 1);
    EXPECT_EQ(s.valence, 3);
    const Vec3 p = r.surface.mesh.point(OpenMesh::VertexHandle(s.vertex));
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(p[c] == 0.0 || p[c] == 1.0) << "not a corner";
  }
  // Exactly aligned to every sharp edge, on both sides.
  const auto& mesh = r.surface.mesh;
  size_t checked = 0;
  for (auto e : mesh.edges()) {
    if (!r.features.isSharpEdge[e.idx()]) continue;
    for (auto h : {e.h0(), e.h1()}) {
      const Vec3 d = mesh.point(h.to()) - mesh.point(h.from());
      Complex z = r.frames.coordinate(h.face().idx(), d);
      z /= std::abs(z);
      const Complex z4 = z * z * z * z;
      EXPECT_LT(std::abs(std::arg(r.field.power[h.face().idx()] / z4)), 1e-9);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2u * 12u * 4u);
}

TEST(CrossFieldSuite, SphereTorusAndFlatShapes) {
  FieldRun sphere = runField(makeSphere(res(8)));
  EXPECT_EQ(sphere.field.indexSum4, 8);
  for (const auto& s : sphere.field.singularities) EXPECT_LE(std::abs(s.index4), 2);
  EXPECT_EQ(sphere.field.singularities.size(), 8u) << "the smoothest sphere field has 8 valence-3 points";

  CrossFieldOptions aligned;
  aligned.curvatureAlignment = 100.0;
  FieldRun torus = runField(makeTorus(2.0, 0.7, res(40)), true, aligned);
  EXPECT_TRUE(torus.field.singularities.empty());
  // Curvature aligned: the cross follows meridians and parallels within a degree.
  double worst = 0;
  for (auto f : torus.surface.mesh.faces()) {
    const Vec3 c = torus.surface.mesh.calc_face_centroid(f);
    const Vec3 parallel = Vec3(-c[1], c[0], 0).normalized();
    Complex z = torus.frames.coordinate(f.idx(), parallel);
    z /= std::abs(z);
    worst = std::max(worst, std::abs(std::arg(torus.field.power[f.idx()] / (z * z * z * z))) / 4);
  }
  EXPECT_LT(worst * 180 / M_PI, 1.0);

  FieldRun square = runField(makeSquare(res(5)));
  ASSERT_EQ(square.field.singularities.size(), 4u);
  for (const auto& s : square.field.singularities) {
    EXPECT_TRUE(s.boundary);
    EXPECT_EQ(s.index4, 1);   // convex corner: one quarter turn
    EXPECT_EQ(s.valence, 2);  // two boundary edges, no inward edge
  }
  for (auto f : square.surface.mesh.faces()) {
    Complex z = square.frames.coordinate(f.idx(), Vec3(1, 0, 0));
    z /= std::abs(z);
    EXPECT_LT(std::abs(std::arg(square.field.power[f.idx()] / (z * z * z * z))), 1e-9);
  }

  FieldRun lshape = runField(makeLShape(res(4)));
  int convex = 0, concave = 0;
  for (const auto& s : lshape.field.singularities) {
    EXPECT_TRUE(s.boundary);
    convex += s.index4 == 1;
    concave += s.index4 == -1;
  }
  EXPECT_EQ(convex, 5);
  EXPECT_EQ(concave, 1);
}

TEST(CrossFieldSuite, InvariantUnderRigidMotionAndScaling) {
  Shape ellipsoid = makeSphere(res(7));
  for (auto& p : ellipsoid.arrays.vertices) {
    p[1] *= 1.5;
    p[2] *= 2.2;
  }
  Shape moved = ellipsoid;
  const double a = 0.7, b = -1.1, s = 3.7;
  for (auto& p : moved.arrays.vertices) {
    // Rotation about z by a, then about x by b, uniform scale s, translation.
    double x = std::cos(a) * p[0] - std::sin(a) * p[1], y = std::sin(a) * p[0] + std::cos(a) * p[1], z = p[2];
    double y2 = std::cos(b) * y - std::sin(b) * z, z2 = std::sin(b) * y + std::cos(b) * z;
    p = {s * x + 10, s * y2 - 4, s * z2 + 2};
  }
  CrossFieldOptions options;
  options.curvatureAlignment = 0.1;
  FieldRun r0 = runField(ellipsoid, false, options), r1 = runField(moved, false, options);
  EXPECT_EQ(r0.field.indexSum4, 8);
  EXPECT_EQ(singularSet(r0.field), singularSet(r1.field));
  FieldRun s0 = runField(makeSphere(res(6))), s1 = runField([&] {
    Shape m = makeSphere(res(6));
    for (auto& p : m.arrays.vertices) p = {-2 * p[1] + 1, 2 * p[0], 2 * p[2] - 3};
    return m;
  }());
  EXPECT_EQ(singularSet(s0.field), singularSet(s1.field));
}

TEST(CrossFieldSuite, GivenFieldIsUsedAndValidated) {
  Shape square = makeSquare(res(3));
  FieldRun r = runField(square);
  CrossField given = computeCrossField(r.surface.mesh, r.frames, r.features, {}, Context{}, &r.field.power);
  EXPECT_EQ(singularSet(given), singularSet(r.field));
  std::vector<Complex> wrong(3, Complex(1, 0));
  EXPECT_INPUT_ERROR(computeCrossField(r.surface.mesh, r.frames, r.features, {}, Context{}, &wrong), "faces");
}

TEST(CrossFieldSuite, CancelTokenStopsTheSolve) {
  FieldRun r = runField(makeSquare(res(2)));
  std::atomic<bool> cancel{true};
  Context context;
  context.cancel = &cancel;
  EXPECT_THROW(computeCrossField(r.surface.mesh, r.frames, r.features, {}, context), CancelledError);
}

TEST(CrossFieldSuite, PoincareHopfOnSharedMeshes) {
  const std::string dir = sharedMesh("");
  if (dir.empty()) GTEST_SKIP() << "../shared/meshes not present";
  size_t checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string ext = entry.path().extension();
    if (ext != ".off" && ext != ".obj") continue;
    if (std::filesystem::file_size(entry.path()) > 2'000'000) continue;  // keep the suite fast
    SurfaceMesh surface;
    try {
      surface = intakeMesh(readMeshFile(entry.path()));
    } catch (const InputError&) {
      continue;  // the known-defective files; intake tests cover their messages
    }
    Features features = detectFeatures(surface.mesh, {}, {});
    FaceFrames frames = computeFaceFrames(surface.mesh);
    CrossField field = computeCrossField(surface.mesh, frames, features, {}, Context{});
    EXPECT_EQ(field.indexSum4, 4 * surface.info.eulerCharacteristic) << entry.path();
    EXPECT_LT(field.maxIndexResidual, 1e-6) << entry.path();
    ++checked;
  }
  EXPECT_GT(checked, 50u);
}

// A given field (one 3D direction per input face) replaces the solve: the solved field handed back
// in gives the same indices; a constant field on a flat square has no interior singularity; wrong
// input is a specific error.
TEST(CrossFieldSuite, GivenFieldReplacesTheSolve) {
  Shape sphere = makeSphere(res(6));
  SurfaceMesh surface = intakeMesh(sphere.arrays);
  LayoutOptions options;
  options.stopAfter = Stage::Field;
  LayoutResult solved;
  runLayout(surface, {}, options, Context{}, solved);
  const FaceFrames frames = computeFaceFrames(surface.mesh);
  options.givenField.assign(surface.info.faces, {0, 0, 0});
  for (auto f : surface.mesh.faces()) {
    const Vec3 w = frames.vector(f.idx(), solved.field->direction[f.idx()]);
    options.givenField[surface.triangleToInputFace[f.idx()]] = {w[0], w[1], w[2]};
  }
  LayoutResult given;
  runLayout(surface, {}, options, Context{}, given);
  EXPECT_EQ(given.field->index4, solved.field->index4);
  EXPECT_EQ(given.field->indexSum4, 8);

  Shape square = makeSquare(res(6, true));
  SurfaceMesh flat = intakeMesh(square.arrays);
  LayoutOptions constant;
  constant.stopAfter = Stage::Field;
  constant.givenField.assign(flat.info.faces, {1.0, 0.3, 0.0});
  LayoutResult c;
  runLayout(flat, {}, constant, Context{}, c);
  for (const auto& s : c.field->singularities) EXPECT_TRUE(s.boundary);

  constant.givenField.pop_back();
  EXPECT_INPUT_ERROR(runLayout(flat, {}, constant, Context{}, c), "directions but the mesh has");
  constant.givenField.assign(flat.info.faces, {0.0, 0.0, 1.0});
  EXPECT_INPUT_ERROR(runLayout(flat, {}, constant, Context{}, c), "normal to the face");
}

// A UV sphere with very thin pole fans (128 x 12): dropping the guidance alone leaves index +1 at
// the poles; the stiffened spokes and unit-value iterations split them into the cube's 8 corners,
// and the result does not depend on the mesh's scale or position.
TEST(CrossFieldSuite, NeedleFanPolesSplitIntoEightCornersAtAnyScale) {
  const Shape sphere = makeUVSphere(128, 12);
  Shape scaled = sphere;
  for (auto& p : scaled.arrays.vertices) p = {1000.0 * p[0] + 7.0, 1000.0 * p[1] - 3.0, 1000.0 * p[2] + 11.0};
  CrossFieldOptions surfaceGuided;
  surfaceGuided.guidance = FieldGuidance::Surface;
  FieldRun a = runField(sphere, false, surfaceGuided), b = runField(scaled, false, surfaceGuided);
  FieldRun c = runField(sphere, false), d = runField(scaled, false);  // either guidance (Auto)
  for (const FieldRun* r : {&a, &b, &c, &d}) {
    if (r == &a || r == &b) EXPECT_GT(r->field.stiffenedFans, 0u);
    EXPECT_EQ(r->field.singularities.size(), 8u);
    for (const auto& s : r->field.singularities) EXPECT_EQ(s.index4, 1);
  }
  EXPECT_EQ(singularSet(a.field), singularSet(b.field));
  EXPECT_EQ(singularSet(c.field), singularSet(d.field));
}

// A scan-like surface: a sphere whose vertices are moved along the normal by noise. Its per-face
// curvature is mostly noise, so the field follows the smoothed copy's (Auto), close to the sphere's
// 8 corners, while the surface's own curvature gives many more singularities. A clean ellipsoid and
// a cube with sharp edges keep their own guidance (nothing to disagree with), so they are unchanged.
TEST(CrossFieldSuite, NoisySurfaceFollowsItsSmoothedCopy) {
  const Shape noisy = noisySphere();
  CrossFieldOptions own;
  own.guidance = FieldGuidance::Surface;
  FieldRun withOwn = runField(noisy, false, own);
  FieldRun automatic = runField(noisy, false);
  EXPECT_FALSE(withOwn.field.followsSmoothedCopy);
  EXPECT_TRUE(automatic.field.followsSmoothedCopy);
  EXPECT_GT(automatic.field.curvatureDisagreementDeg, own.stableCurvatureDegrees);
  EXPECT_EQ(automatic.field.indexSum4, 8);
  EXPECT_EQ(automatic.field.collapsedFaces, 0u);
  // Measured: 68 with the surface's own curvature, 12 with the copy's (a smoothing over 0.01 of the
  // diagonal is half an edge here, so a few noise singularities are left).
  EXPECT_LE(automatic.field.singularities.size(), 16u);
  EXPECT_GE(withOwn.field.singularities.size(), 4 * automatic.field.singularities.size())
      << "the noise's curvature should make many more singularities";

  Shape ellipsoid = makeSphere(res(10));
  for (auto& p : ellipsoid.arrays.vertices) p = {p[0], 1.5 * p[1], 2.2 * p[2]};
  for (const Shape& clean : {ellipsoid, makeCube(res(5))}) {
    FieldRun a = runField(clean, true), s = runField(clean, true, own);
    EXPECT_FALSE(a.field.followsSmoothedCopy);
    EXPECT_LT(a.field.curvatureDisagreementDeg, own.stableCurvatureDegrees);
    EXPECT_EQ(singularSet(a.field), singularSet(s.field));
  }
  CrossFieldOptions bad;
  bad.smoothingScale = -1;
  EXPECT_THROW(runField(ellipsoid, true, bad), InputError);
}

TEST(CrossFieldSuite, DiffusionKeepsTheTotalAndSpreadsASpike) {
  const SurfaceMesh sphere = intakeMesh(makeSphere(res(12)).arrays);
  const TriMesh& mesh = sphere.mesh;
  std::vector<double> amount(mesh.n_vertices(), 0.0);
  amount[7] = 1.0;
  const double diagonal = boundingDiagonal(mesh);
  const VertexDiffusion diffusion = diffuseVertexQuantity(mesh, amount, std::pow(0.05 * diagonal, 2));
  const std::vector<double>& spread = diffusion.spread;
  double total = 0;
  for (double a : spread) {
    total += a;
    EXPECT_GE(a, -1e-12);
  }
  EXPECT_NEAR(total, 1.0, 1e-9);
  EXPECT_LT(spread[7], 0.5);
  EXPECT_EQ(std::max_element(spread.begin(), spread.end()) - spread.begin(), 7);
  for (auto w : mesh.vv_range(OpenMesh::VertexHandle(7))) EXPECT_GT(spread[w.idx()], 0.01);
  // Every vertex's change is the net flow along its edges.
  std::vector<double> inflow(mesh.n_vertices(), 0.0);
  for (auto e : mesh.edges()) {
    const auto h = mesh.halfedge_handle(e, 0);
    inflow[mesh.to_vertex_handle(h).idx()] += diffusion.edgeFlow[e.idx()];
    inflow[mesh.from_vertex_handle(h).idx()] -= diffusion.edgeFlow[e.idx()];
  }
  for (auto v : mesh.vertices()) EXPECT_NEAR(spread[v.idx()] - amount[v.idx()], inflow[v.idx()], 1e-12);
  // No time: nothing moves.
  const std::vector<double> same = diffuseVertexQuantity(mesh, amount, 0.0).spread;
  EXPECT_NEAR(same[7], 1.0, 1e-9);
}

// A stray triangle far smaller than the diffusion's reach (the trivial connection diffuses for 1e4
// squared diagonals): its masses were below rounding against its weights, its block singular in
// floating point, and the factorization failed ("internal: diffusion: factorization failed" on a
// frame with a spike and a stray triangle, with --dipole-radius). Now the solve goes through: the
// surface keeps its total exactly, the stray triangle its own to within the rounding of a block at
// the edge of double precision (its masses floored at 1e-14 of the weights' scale).
TEST(CrossFieldSuite, DiffusionCopesWithAStrayTriangleFarSmallerThanItsReach) {
  MeshArrays arrays = makeSphere(res(6)).arrays;
  const int32_t first = int32_t(arrays.vertices.size());
  arrays.vertices.push_back({0.0, 0.0, 0.0});
  arrays.vertices.push_back({2e-6, 0.0, 0.0});
  arrays.vertices.push_back({0.0, 2e-6, 0.0});
  arrays.faceSizes.push_back(3);
  arrays.faceIndices.insert(arrays.faceIndices.end(), {first, first + 1, first + 2});
  const SurfaceMesh surface = intakeMesh(arrays);
  const TriMesh& mesh = surface.mesh;
  std::vector<double> amount(mesh.n_vertices(), 0.0);
  amount[0] = 1.0;
  const int stray = surface.inputToVertex[size_t(first)];
  amount[size_t(stray)] = 0.25;
  const double diagonal = boundingDiagonal(mesh);
  const VertexDiffusion diffusion = diffuseVertexQuantity(mesh, amount, 1e4 * diagonal * diagonal, true);
  double sphere = 0, strayTotal = 0;
  for (auto v : mesh.vertices()) {
    const bool onStray = v.idx() >= stray && v.idx() < stray + 3;
    ASSERT_TRUE(std::isfinite(diffusion.spread[v.idx()]));
    (onStray ? strayTotal : sphere) += diffusion.spread[v.idx()];
  }
  EXPECT_NEAR(sphere, 1.0, 1e-9);
  EXPECT_NEAR(strayTotal, 0.25, 0.05);
}

// A scan's spikes: single vertices pushed out or in by a few edge lengths are cones so sharp (defects
// far beyond 45 degrees) that every field smooth under the surface's transport winds round them.
// Where the field follows the smoothed copy, their defect beyond 22.5 degrees is spread over the
// smoothing scale for the smoothness energy; indices are still the surface's (Poincare-Hopf holds).
TEST(CrossFieldSuite, SpikesOfANoisySurfaceMakeNoSingularities) {
  int pushed = 0;
  const Shape spiky = spikySphere(pushed);
  CrossFieldOptions options;
  options.smoothingScale = 0.04;  // two edge lengths: the copy has no spikes
  CrossFieldOptions noSpread = options;
  noSpread.spikeDefectDegrees = 1e6;
  FieldRun spread = runField(spiky, false, options), kept = runField(spiky, false, noSpread);
  ASSERT_TRUE(spread.field.followsSmoothedCopy);
  ASSERT_TRUE(kept.field.followsSmoothedCopy);
  EXPECT_EQ(kept.field.spreadSpikeVertices, 0u);
  EXPECT_GE(spread.field.spreadSpikeVertices, size_t(pushed));
  EXPECT_EQ(spread.field.indexSum4, 8);
  EXPECT_EQ(kept.field.indexSum4, 8);
  int singularSpikes = 0;
  for (const auto& x : kept.field.singularities) singularSpikes += x.vertex % 61 == 5;
  // Measured: 57 spikes and pits; 112 singularities without the spread (38 at the spikes
  // themselves), 10 with it; the copy's field has 8.
  EXPECT_GE(singularSpikes, pushed / 3) << "the spikes should force singularities on a field smooth on the surface";
  EXPECT_LE(spread.field.singularities.size(), 16u);
  EXPECT_GE(kept.field.singularities.size(), 5 * spread.field.singularities.size());

  // Two components, one with a boundary (a face taken out: a disc): each is spread and solved on its
  // own, Poincare-Hopf holds for both together (4 x (2 + 1)), no spike is left singular.
  Shape two = spiky;
  const int32_t offset = int32_t(spiky.arrays.vertices.size());
  for (auto p : spiky.arrays.vertices) two.arrays.vertices.push_back({p[0] + 3.0, p[1], p[2]});
  for (size_t f = 1; f < spiky.arrays.faceSizes.size(); ++f) two.arrays.faceSizes.push_back(spiky.arrays.faceSizes[f]);
  for (size_t k = size_t(spiky.arrays.faceSizes[0]); k < spiky.arrays.faceIndices.size(); ++k)
    two.arrays.faceIndices.push_back(spiky.arrays.faceIndices[k] + offset);
  FieldRun both = runField(two, false, options);
  ASSERT_TRUE(both.field.followsSmoothedCopy);
  EXPECT_EQ(both.field.indexSum4, 12);
  EXPECT_GE(both.field.spreadSpikeVertices, 2 * spread.field.spreadSpikeVertices - 6);
  EXPECT_LE(both.field.singularities.size(), 2 * spread.field.singularities.size() + 8);
}

// A boundary corner sharper than the field's turn: the smoothest field made a flat 30-60-90
// triangle's 30 degree corner a cusp (index +1/2, valence 1: its one port has no partner, and the
// layout failed with "no perfect matching"). Its fan now turns the field by angle - a quarter turn:
// every boundary vertex has index <= +1/4, the sum still 4 x 1.
TEST(CrossFieldSuite, SharpBoundaryCornersBecomeQuadCornersNotCusps) {
  for (double width : {std::sqrt(3.0), 1.2, 3.0}) {
    FieldRun r = runField(makeFlatTriangle(width, 20));
    EXPECT_EQ(r.field.indexSum4, 4) << "width " << width;
    EXPECT_GE(r.field.repairedBoundaryCorners, 1u) << "width " << width;
    for (const Singularity& s : r.field.singularities) {
      EXPECT_LE(s.index4, 1) << "width " << width << ": vertex " << s.vertex << " has index " << s.index4 << "/4";
      EXPECT_GE(s.valence, 2) << "width " << width << ": vertex " << s.vertex;
    }
    // A right angle is no cusp: the square's field is left as it was.
    FieldRun square = runField(makeSquare(res(6)));
    EXPECT_EQ(square.field.repairedBoundaryCorners, 0u);
  }
}

// An ear: a boundary vertex with a single triangle, where the boundary bends by 20 degrees. The
// smoothest field leaves it straight, so its triangle's corner there is a half turn in the
// parameterization and the triangle collapses onto the boundary isoline (Beetle: two such, and a
// separatrix along the boundary cut a sliver patch off at each). It is made a quad corner instead.
TEST(CrossFieldSuite, EarTrianglesOnTheBoundaryDoNotCollapse) {
  Shape shape = makeSquare(res(4));
  auto& a = shape.arrays;
  auto vertexAt = [&](double x, double y) {
    for (size_t v = 0; v < a.vertices.size(); ++v)
      if (std::abs(a.vertices[v][0] - x) < 1e-12 && std::abs(a.vertices[v][1] - y) < 1e-12) return int(v);
    return -1;
  };
  const int left = vertexAt(0.25, 0.0), right = vertexAt(0.5, 0.0);
  ASSERT_GE(left, 0);
  ASSERT_GE(right, 0);
  a.vertices.push_back({0.375, -0.125 * std::tan(10.0 * M_PI / 180.0), 0.0});  // the boundary bends 20 degrees there
  addTriangle(a, right, left, int(a.vertices.size()) - 1);
  FieldRun r = runField(shape);
  EXPECT_EQ(r.field.indexSum4, 4);
  EXPECT_GE(r.field.repairedBoundaryCorners, 1u);
  const int ear = r.surface.inputToVertex[a.vertices.size() - 1];
  EXPECT_EQ(r.field.index4[ear], 1) << "the ear's vertex is a quad corner";

  SurfaceMesh surface = intakeMesh(shape.arrays);
  LayoutResult result;
  runLayout(surface, {}, LayoutOptions{}, Context{}, result);
  ASSERT_TRUE(result.parameterization);
  EXPECT_EQ(result.parameterization->flippedTriangles, 0u) << "no triangle collapsed or folded";
  ASSERT_TRUE(result.patches) << result.failure;
  EXPECT_TRUE(result.patches->valid);
}

// A crease leaving another at a sharp angle (Fandisk's blends, marked by angle, leave its 90 degree
// creases at about 30 degrees): a flat disk with sharp spokes at 0 and 180 degrees, through the
// centre, and one at 15 or 30. The smoothest field follows all three with no turn at the centre
// (index 0), so the sector between the two close spokes has no quarter turn: both spokes are the same
// isoline, and its triangles collapse. The sector now gets a quarter turn, the centre index -1/4
// (sectors of 1, 2 and 2 quarter turns). At 60 degrees the field already turns by a quarter in it and
// in the 120 degree sector next to it: nothing to repair.
TEST(CrossFieldSuite, CreaseLeavingAnotherAtASharpAngleGetsAQuadCorner) {
  for (int spoke : {1, 2, 4}) {  // 15, 30 and 60 degrees
    FieldRun r = runField(makePolarDisk(24, 8, {0, spoke, 12}));
    const int centre = r.surface.inputToVertex[0];
    EXPECT_EQ(r.field.indexSum4, 4) << "spoke " << spoke;
    EXPECT_LT(r.field.maxIndexResidual, 1e-6);
    if (spoke < 4) {
      EXPECT_EQ(r.field.repairedSharpCorners, 1u) << "spoke " << spoke;
      EXPECT_EQ(r.field.index4[centre], -1) << "spoke " << spoke;
    } else {
      EXPECT_EQ(r.field.repairedSharpCorners, 0u);
      EXPECT_EQ(r.field.index4[centre], 0) << "sectors of 1, 1 and 2 quarter turns";
    }
    EXPECT_EQ(r.field.repairedBoundaryCorners, 0u) << "the rim is smooth";
  }
}

// A sliver along a straight crease: a flat grid with a sharp row, where one crease edge is replaced
// by two through a vertex 1/100 of a cell above it, with a triangle of almost 180 degrees below. Its
// sector between the two sharp edges has a half turn, as a straight crease should: it is not a
// corner, and the repair leaves it alone (made a quad corner, it would distort everything round it).
TEST(CrossFieldSuite, SliverAlongAStraightCreaseIsNotMadeACorner) {
  const int n = 8, row = 4, cell = 3;
  Shape shape;
  auto& a = shape.arrays;
  auto at = [&](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) a.vertices.push_back({double(i) / n, double(j) / n, 0.0});
  const int sliver = int(a.vertices.size());
  a.vertices.push_back({(cell + 0.5) / n, (row + 0.01) / n, 0.0});
  auto triangle = [&](int x, int y, int z) { addTriangle(a, x, y, z); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int p = at(i, j), q = at(i + 1, j), r = at(i + 1, j + 1), s = at(i, j + 1);
      if (i == cell && j == row) {  // the triangle above the crease edge p-q, split round the sliver
        triangle(p, q, sliver);
        triangle(p, sliver, r);
        triangle(sliver, q, r);
      } else {
        triangle(p, q, r);
      }
      triangle(p, r, s);
    }
  for (int i = 0; i < n; ++i)
    if (i == cell) {
      shape.sharpEdges.push_back({at(i, row), sliver});
      shape.sharpEdges.push_back({sliver, at(i + 1, row)});
    } else {
      shape.sharpEdges.push_back({at(i, row), at(i + 1, row)});
    }
  FieldRun r = runField(shape);
  EXPECT_EQ(r.field.indexSum4, 4);
  EXPECT_EQ(r.field.repairedSharpCorners, 0u);
  EXPECT_EQ(r.field.index4[r.surface.inputToVertex[sliver]], 0) << "the sliver's vertex is regular";
}

// Crane et al.'s trivial connection: after the turn, the holonomy round every inner vertex is its
// prescribed quarter turns (here 8 cube corners at arbitrary vertices of a sphere), whatever its
// angle defect was.
TEST(CrossFieldSuite, TrivialConnectionHasThePrescribedHolonomy) {
  const SurfaceMesh sphere = intakeMesh(makeSphere(res(8)).arrays);
  const TriMesh& mesh = sphere.mesh;
  const FaceFrames frames = computeFaceFrames(mesh);
  std::vector<int> prescribed(mesh.n_vertices(), 0);
  for (int k = 0; k < 8; ++k) prescribed[(37 * k + 11) % mesh.n_vertices()] += 1;
  const std::vector<char> noFeatures(mesh.n_vertices(), 0);
  const std::vector<Complex> turned = trivialConnection(mesh, frames, prescribed, noFeatures, boundingDiagonal(mesh));
  double worst = 0, largestTurn = 0;
  for (auto v : mesh.vertices()) {
    double holonomy = 2 * M_PI;
    for (auto h : mesh.vih_range(v)) {
      holonomy -= cornerAngle(mesh, h);
      const double turn = std::arg(turned[h.idx()] / frames.transport[h.idx()]);  // into v across h
      holonomy += turn;
      largestTurn = std::max(largestTurn, std::abs(turn));
    }
    worst = std::max(worst, std::abs(holonomy - M_PI / 2 * prescribed[v.idx()]));
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(largestTurn, M_PI / 4) << "a turn this large would change the matching across the edge";
}

// A close pair of opposite singularities (dipoleRadius): the spikes of a sphere that the field is
// not allowed to spread make pairs round them; cancelling them leaves far fewer, with Poincare-Hopf
// intact, and radius 0 changes nothing.
TEST(CrossFieldSuite, CloseSingularityPairsAreCancelled) {
  int pushed = 0;
  const Shape spiky = spikySphere(pushed);
  CrossFieldOptions options;
  options.smoothingScale = 0.04;
  options.spikeDefectDegrees = 1e6;  // the spikes are not spread: they make singularity pairs
  CrossFieldOptions cancelling = options;
  cancelling.dipoleRadius = 0.05;
  FieldRun kept = runField(spiky, false, options), cancelled = runField(spiky, false, cancelling);
  EXPECT_EQ(kept.field.cancelledDipoles, 0u);
  EXPECT_GT(cancelled.field.cancelledDipoles, 0u);
  EXPECT_EQ(cancelled.field.indexSum4, 8);
  EXPECT_LT(cancelled.field.maxIndexResidual, 1e-6);
  EXPECT_LE(2 * cancelled.field.singularities.size(), kept.field.singularities.size());

  CrossFieldOptions bad = options;
  bad.dipoleRadius = -0.1;
  EXPECT_THROW(runField(spiky, false, bad), InputError);

  // A noisy sphere's smoothed copy keeps pairs of its own, and they are cancelled too; but the
  // guidance is decided by the copy's field as it was before: the disagreement measured is the same
  // to the last bit (a cancelled pair turns the copy's field away from the curvature on purpose).
  const Shape noisy = noisySphere();
  CrossFieldOptions copyPairs;
  copyPairs.dipoleRadius = 0.1;
  FieldRun plain = runField(noisy, false), paired = runField(noisy, false, copyPairs);
  EXPECT_GT(paired.field.smoothedCopyCancelledDipoles, 0u);
  EXPECT_EQ(paired.field.curvatureDisagreementDeg, plain.field.curvatureDisagreementDeg);
  EXPECT_EQ(paired.field.followsSmoothedCopy, plain.field.followsSmoothedCopy);
}
