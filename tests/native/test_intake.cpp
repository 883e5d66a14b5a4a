#include <gtest/gtest.h>

#include <numeric>
#include <random>

#include "quadmatch/features.h"
#include "quadmatch/geometry.h"
#include "quadmatch/intake.h"
#include "quadmatch/polygon_triangulation.h"
#include "quadmatch/refinement.h"
#include "quadmatch/shapes.h"
#include "test_helpers.h"

using namespace quadmatch;

namespace {
MeshArrays tetra() {
  MeshArrays a;
  a.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  a.faceSizes = {3, 3, 3, 3};
  a.faceIndices = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2};
  return a;
}
}  // namespace

TEST(IntakeSuite, ReadsEveryFormat) {
  for (const char* name : {"tetra.obj", "tetra.off", "tetra.ply", "tetra.stl"}) {
    SurfaceMesh s = intakeMesh(readMeshFile(testData(name)));
    EXPECT_EQ(s.info.vertices, 4u) << name;
    EXPECT_EQ(s.info.triangles, 4u) << name;
    EXPECT_EQ(s.info.eulerCharacteristic, 2) << name;
    EXPECT_EQ(s.info.genus, 0) << name;
    EXPECT_EQ(s.info.boundaryLoops, 0u) << name;
  }
}

TEST(IntakeSuite, RoundTripArraysToMesh) {
  MeshArrays a = tetra();
  SurfaceMesh s = intakeMesh(a);
  ASSERT_EQ(s.mesh.n_vertices(), a.vertices.size());
  for (size_t v = 0; v < a.vertices.size(); ++v)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(s.mesh.point(OpenMesh::VertexHandle(int(v)))[c], a.vertices[v][c]);
  for (auto f : s.mesh.faces()) {
    const int input = s.triangleToInputFace[f.idx()];
    std::vector<int> corners;
    for (auto h : f.halfedges()) corners.push_back(h.from().idx());
    // Same cyclic order as the input face.
    std::vector<int> expected(a.faceIndices.begin() + 3 * input, a.faceIndices.begin() + 3 * input + 3);
    auto it = std::find(expected.begin(), expected.end(), corners[0]);
    ASSERT_NE(it, expected.end());
    std::rotate(expected.begin(), it, expected.end());
    EXPECT_EQ(corners, expected);
  }
}

TEST(IntakeSuite, KeepsPureQuads) {
  ShapeOptions o;
  o.quads = true;
  o.resolution = 3;
  Shape cube = makeCube(o);
  SurfaceMesh s = intakeMesh(cube.arrays);
  EXPECT_EQ(s.info.faceType, FaceType::Quad);
  ASSERT_EQ(s.quads.size(), 54u);
  EXPECT_EQ(s.info.eulerCharacteristic, 2);
  // Triangles 2q and 2q+1 are the quad split along its corners 0-2.
  for (size_t q = 0; q < s.quads.size(); ++q) {
    auto f = s.mesh.face_handle(int(2 * q));
    std::set<int> tri;
    for (auto v : s.mesh.fv_range(f)) tri.insert(v.idx());
    EXPECT_TRUE(tri.count(s.quads[q][0]) && tri.count(s.quads[q][2]));
  }
}

TEST(IntakeSuite, QuadDiagonalAvoidsExistingEdges) {
  // A "doublet": two quads sharing two edges at the valence-2 vertex 3. Both contain the corners 0
  // and 2, so splitting both along 0-2 would give an edge with 4 triangles.
  MeshArrays a;
  a.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0.4, 0.6, 0}, {0, 1, 0}};
  a.faceSizes = {4, 4};
  a.faceIndices = {0, 1, 2, 3, 0, 3, 2, 4};
  SurfaceMesh s = intakeMesh(a);
  EXPECT_EQ(s.info.triangles, 4u);
  EXPECT_EQ(s.info.faceType, FaceType::Quad);
  EXPECT_EQ(s.info.eulerCharacteristic, 1);
  EXPECT_EQ(s.quads[1][0], 3);  // the second quad starts at the corner of its other diagonal
}

namespace {
/// Signed area of each triangle of `s` in the xy plane (the meshes below are flat, facing +z).
std::vector<double> xyAreas(const SurfaceMesh& s) {
  std::vector<double> areas;
  for (auto f : s.mesh.faces()) {
    std::vector<OpenMesh::Vec3d> p;
    for (auto v : s.mesh.fv_range(f)) p.push_back(s.mesh.point(v));
    areas.push_back(0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0])));
  }
  return areas;
}
}  // namespace

// A Boolean's n-gons (Blender: a cube face round a cylinder's hole, a 29-gon) are concave and have
// corners in the middle of straight sides; their fans from the first corner overlapped themselves or
// had no area, and the intake refused the mesh ("non-manifold edge", "zero area"). Ear clipping cuts
// them inside themselves; a convex polygon keeps its fan.
TEST(IntakeSuite, ConcavePolygonsAreCutInsideThemselves) {
  // A 3 x 3 frame round a 1 x 1 hole, as two U-shaped 8-gons (each concave at two corners).
  MeshArrays frame;
  frame.vertices = {{0, 0, 0}, {1.5, 0, 0}, {1.5, 1, 0}, {1, 1, 0}, {1, 2, 0}, {1.5, 2, 0}, {1.5, 3, 0}, {0, 3, 0},
                    {3, 0, 0}, {3, 3, 0}, {2, 2, 0}, {2, 1, 0}};
  frame.faceSizes = {8, 8};
  frame.faceIndices = {0, 1, 2, 3, 4, 5, 6, 7, 1, 8, 9, 6, 5, 10, 11, 2};
  const SurfaceMesh cut = intakeMesh(frame);
  EXPECT_EQ(cut.info.triangles, 12u);
  EXPECT_EQ(cut.info.eulerCharacteristic, 0);
  EXPECT_EQ(cut.info.boundaryLoops, 2u);
  double total = 0;
  for (double a : xyAreas(cut)) {
    EXPECT_GT(a, 1e-3);  // facing up, none folded over
    total += a;
  }
  EXPECT_NEAR(total, 8.0, 1e-12);

  // A square with a corner in the middle of each side: no triangle of zero area (its fan's first
  // triangle, corners 0, 1, 2, lay on one side).
  MeshArrays sides;
  sides.vertices = {{0, 0, 0}, {0.5, 0, 0}, {1, 0, 0}, {1, 0.5, 0}, {1, 1, 0}, {0.5, 1, 0}, {0, 1, 0}, {0, 0.5, 0}};
  sides.faceSizes = {8};
  sides.faceIndices = {0, 1, 2, 3, 4, 5, 6, 7};
  const SurfaceMesh square = intakeMesh(sides);
  EXPECT_EQ(square.info.triangles, 6u);
  total = 0;
  for (double a : xyAreas(square)) {
    EXPECT_GT(a, 1e-3);
    total += a;
  }
  EXPECT_NEAR(total, 1.0, 1e-12);

  // A dart (a quad concave at corner 1) beside a triangle: cut along 1-3, the diagonal inside it,
  // although 0-2 is the shorter one.
  MeshArrays dart;
  dart.vertices = {{0, 0, 0}, {0.5, 0.3, 0}, {1, 0, 0}, {0.5, 3, 0}, {2, 1.5, 0}};
  dart.faceSizes = {4, 3};
  dart.faceIndices = {0, 1, 2, 3, 2, 4, 3};
  for (double a : xyAreas(intakeMesh(dart))) EXPECT_GT(a, 1e-3);

  // A convex hexagon: the fan from its first corner, as before.
  MeshArrays hexagon;
  for (int k = 0; k < 6; ++k) hexagon.vertices.push_back({std::cos(k * M_PI / 3), std::sin(k * M_PI / 3), 0});
  hexagon.faceSizes = {6};
  hexagon.faceIndices = {0, 1, 2, 3, 4, 5};
  const SurfaceMesh fan = intakeMesh(hexagon);
  std::set<std::set<int>> triangles, expected{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 5}};
  for (auto f : fan.mesh.faces()) {
    std::set<int> t;
    for (auto v : fan.mesh.fv_range(f)) t.insert(v.idx());
    triangles.insert(t);
  }
  EXPECT_EQ(triangles, expected);

  // An edge another face already has is not taken as a diagonal (it would get 4 triangles).
  std::vector<Point3> pentagon;
  for (int k = 0; k < 5; ++k) pentagon.push_back({std::cos(k * 0.4 * M_PI), std::sin(k * 0.4 * M_PI), 0});
  const int32_t corners[5] = {0, 1, 2, 3, 4};
  std::set<std::pair<int32_t, int32_t>> added;
  const auto avoided = triangulatePolygon(
      pentagon, corners, 5, 1e-12, [](int32_t a, int32_t b) { return std::minmax(a, b) == std::minmax(0, 2); },
      [&](int32_t a, int32_t b) { added.insert(std::minmax(a, b)); });
  EXPECT_EQ(avoided.size(), 3u);
  EXPECT_EQ(added.size(), 2u);
  EXPECT_FALSE(added.count({0, 2}));

  // Two corners at one point: named as a side of zero length.
  MeshArrays coincident = sides;
  coincident.vertices[2] = coincident.vertices[3];
  EXPECT_INPUT_ERROR(intakeMesh(coincident), "face 0 has a side of zero length: its vertices 2 and 3 are at one point");
}

// Random star-shaped polygons (simple, most of them concave; some with corners on straight lines):
// ear clipping gives n - 2 triangles in the polygon's orientation that tile it (their areas add up to
// its area and no corner lies inside one). Self-intersecting ones still give n - 2 triangles.
TEST(IntakeSuite, EarClippingTilesRandomStarShapedPolygons) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto never = [](int32_t, int32_t) { return false; };
  const auto ignore = [](int32_t, int32_t) {};
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 4 + trial % 37;
    std::vector<Point3> points;  // corner k at an angle in [k, k + 0.8] / n turns: star-shaped round 0
    for (int k = 0; k < n; ++k) {
      const double angle = 2 * M_PI * (k + 0.8 * unit(random)) / n, r = 0.2 + unit(random);
      points.push_back({r * std::cos(angle), r * std::sin(angle), 0.1 * unit(random) * (trial % 2)});
    }
    if (trial % 5 == 0 && n >= 8)  // corners on the segment between their neighbours (less than a half turn apart)
      for (int k = 1; k + 1 < n; k += 3)
        for (int c = 0; c < 3; ++c) points[size_t(k)][c] = 0.5 * (points[size_t(k - 1)][c] + points[size_t(k + 1)][c]);
    std::vector<int32_t> corners(static_cast<size_t>(n));
    std::iota(corners.begin(), corners.end(), 0);
    const auto triangles = triangulatePolygon(points, corners.data(), n, 1e-14, never, ignore);
    ASSERT_EQ(triangles.size(), size_t(n - 2)) << "trial " << trial;
    if (trial % 2) continue;  // (the planar ones: areas in the xy plane)
    auto cross2 = [&](int a, int b, int c) {
      const auto &p = points[size_t(a)], &q = points[size_t(b)], &r = points[size_t(c)];
      return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
    };
    double polygonArea = 0;
    for (int k = 1; k + 1 < n; ++k) polygonArea += 0.5 * cross2(0, k, k + 1);
    double total = 0;
    for (const auto& t : triangles) {
      const double area = 0.5 * cross2(t[0], t[1], t[2]);
      EXPECT_GT(area, 0) << "trial " << trial;
      total += area;
      for (int k = 0; k < n; ++k) {
        if (k == t[0] || k == t[1] || k == t[2]) continue;
        const bool inside = cross2(t[0], t[1], k) > 1e-12 && cross2(t[1], t[2], k) > 1e-12 && cross2(t[2], t[0], k) > 1e-12;
        EXPECT_FALSE(inside) << "trial " << trial << ": corner " << k;
      }
    }
    EXPECT_NEAR(total, polygonArea, 1e-9) << "trial " << trial;
  }
  // Self-intersecting (a bow tie and a pentagram): n - 2 triangles, no hang.
  const std::vector<Point3> bowtie{{0, 0, 0}, {1, 1, 0}, {1, 0, 0}, {0, 1, 0}};
  const int32_t four[4] = {0, 1, 2, 3};
  EXPECT_EQ(triangulatePolygon(bowtie, four, 4, 1e-14, never, ignore).size(), 2u);
  std::vector<Point3> star;
  for (int k = 0; k < 5; ++k) star.push_back({std::cos(k * 0.8 * M_PI), std::sin(k * 0.8 * M_PI), 0});
  const int32_t five[5] = {0, 1, 2, 3, 4};
  EXPECT_EQ(triangulatePolygon(star, five, 5, 1e-14, never, ignore).size(), 3u);
}

TEST(IntakeSuite, EveryDefectHasItsMessage) {
  MeshArrays empty;
  EXPECT_INPUT_ERROR(intakeMesh(empty), "empty");
  MeshArrays noFaces = tetra();
  noFaces.faceSizes.clear();
  noFaces.faceIndices.clear();
  EXPECT_INPUT_ERROR(intakeMesh(noFaces), "no faces");
  MeshArrays nan = tetra();
  nan.vertices[2][1] = std::nan("");
  EXPECT_INPUT_ERROR(intakeMesh(nan), "vertex 2 has a non-finite coordinate");
  MeshArrays range = tetra();
  range.faceIndices[7] = 9;
  EXPECT_INPUT_ERROR(intakeMesh(range), "face 2 refers to vertex 9");
  MeshArrays negative = tetra();
  negative.faceIndices[0] = -1;
  EXPECT_INPUT_ERROR(intakeMesh(negative), "refers to vertex -1");
  MeshArrays repeated = tetra();
  repeated.faceIndices[4] = 0;
  EXPECT_INPUT_ERROR(intakeMesh(repeated), "face 1 uses vertex 0 more than once");
  MeshArrays sizes = tetra();
  sizes.faceSizes[0] = 2;
  EXPECT_INPUT_ERROR(intakeMesh(sizes), "face 0 has 2 vertices");
  EXPECT_INPUT_ERROR(intakeMesh(readMeshFile(testData("duplicate.obj"))), "are duplicates (same vertices): delete one");
  // A flap folded onto the tetrahedron's edge 0-1 (two triangles on 0, 1 and a new vertex 4, as
  // triangulated Suzanne has): deleting one of them would leave edge 0-1 with three faces.
  MeshArrays flap = tetra();
  flap.vertices.push_back({0.5, -0.5, 0.0});
  flap.faceSizes.insert(flap.faceSizes.end(), {3, 3});
  flap.faceIndices.insert(flap.faceIndices.end(), {0, 1, 4, 1, 0, 4});
  EXPECT_INPUT_ERROR(intakeMesh(flap), "faces 4 and 5 are duplicates (same vertices), a flap on edge 0-1, which has two other faces: delete both");
  EXPECT_INPUT_ERROR(intakeMesh(readMeshFile(testData("zero_area.obj"))), "zero area");
  EXPECT_INPUT_ERROR(intakeMesh(readMeshFile(testData("nonmanifold.obj"))), "non-manifold edge between vertices 0 and 1");
  EXPECT_INPUT_ERROR(intakeMesh(readMeshFile(testData("bowtie.obj"))), "non-manifold vertex 0");
  // A vertex duplicated for one triangle: a crack of zero width, whose tips' rims turn by a half
  // turn. Laid out as a boundary, with a warning that names it.
  {
    const SurfaceMesh cracked = intakeMesh(readMeshFile(testData("crack.obj")));
    EXPECT_EQ(cracked.info.zeroWidthCrack,
              "boundary vertex 5 at (1, 1, 0) is the tip of a crack of zero width (its rim edges to vertices 10 and 16 "
              "leave it in the same direction; 2 such tips)");
    ASSERT_EQ(cracked.info.warnings.size(), 1u);
    EXPECT_NE(cracked.info.warnings.back().find("merge its vertices"), std::string::npos);
    MeshArrays slit = readMeshFile(testData("crack.obj"));
    slit.vertices[16][0] += 1e-6;  // moved apart a little: a narrow slit like any other
    const SurfaceMesh opened = intakeMesh(slit);
    EXPECT_TRUE(opened.info.zeroWidthCrack.empty());
    EXPECT_EQ(opened.info.boundaryLoops, 2u);
  }
  // Pieces that touch without being joined (Blender's text converted to a mesh: a letter's caps and
  // sides): the components warning says where, and what to do. Two squares side by side, the shared
  // side's vertices duplicated; moved apart, or not touching, it says nothing of it.
  {
    MeshArrays pieces;
    pieces.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {1, 0, 0}, {2, 0, 0}, {2, 1, 0}, {1, 1, 0}};
    pieces.faceSizes = {4, 4};
    pieces.faceIndices = {0, 1, 2, 3, 4, 5, 6, 7};
    const SurfaceMesh touching = intakeMesh(pieces);
    ASSERT_EQ(touching.info.warnings.size(), 1u);
    EXPECT_EQ(touching.info.warnings[0],
              "the mesh has 2 connected components; each is laid out on its own; 4 of their boundary vertices lie "
              "at the positions of another component's (the first: vertices 1 and 4 at (1, 0, 0)), so pieces that "
              "touch there are laid out apart, their seams as boundaries; if they are meant to be one surface, "
              "merge them (Blender: Mesh > Clean Up > Merge by Distance)");
    for (auto& p : pieces.vertices)
      if (&p - pieces.vertices.data() >= 4) p[0] += 0.5;  // the second square moved away
    const SurfaceMesh apart = intakeMesh(pieces);
    ASSERT_EQ(apart.info.warnings.size(), 1u);
    EXPECT_EQ(apart.info.warnings[0], "the mesh has 2 connected components; each is laid out on its own");
  }
  // Far from the origin against its size: a warning that says how little of the shape a double
  // resolves there (1e12 out, a sphere 4 across: 5e-5 of it); 1e5 out, a square 1 cm across, is fine.
  {
    const SurfaceMesh far = intakeMesh(readMeshFile(testData("far_noisy_sphere.obj")));
    EXPECT_NE(far.info.farFromOrigin.find("the mesh lies 1e+12 from the origin against a size of 4.11"),
              std::string::npos) << far.info.farFromOrigin;
    ASSERT_FALSE(far.info.warnings.empty());
    EXPECT_NE(far.info.warnings.back().find("move it near the origin"), std::string::npos);
    EXPECT_TRUE(intakeMesh(readMeshFile(testData("far_square.obj"))).info.farFromOrigin.empty());
  }
  EXPECT_INPUT_ERROR(intakeMesh(readMeshFile(testData("inconsistent.obj"))), "oriented inconsistently");
  EXPECT_INPUT_ERROR(readMeshFile(testData("truncated.off")), "truncated");
  EXPECT_INPUT_ERROR(readMeshFile(testData("nan.obj")), "non-finite coordinate 'nan'");
  EXPECT_INPUT_ERROR(readMeshFile(testData("inf.off")), "non-finite coordinate 'inf'");
  // Finite but beyond single precision: the readers dropped the vertex, and the error blamed the file.
  EXPECT_INPUT_ERROR(readMeshFile(testData("beyond_float.obj")), "vertex 1 (line 2 of");
  EXPECT_INPUT_ERROR(readMeshFile(testData("beyond_float.obj")), "coordinate '1e300' beyond single precision");
  EXPECT_INPUT_ERROR(readMeshFile(testData("beyond_float.off")), "vertex 2 of");
  EXPECT_INPUT_ERROR(readMeshFile(testData("beyond_float.off")), "coordinate '-4e38' beyond single precision");
  // OBJ face lines the reader drops (the error blamed the file): named with their line and defect.
  EXPECT_INPUT_ERROR(readMeshFile(testData("degenerate_face.obj")), "face 1 (line 7 of");
  EXPECT_INPUT_ERROR(readMeshFile(testData("degenerate_face.obj")), "uses vertex 1 more than once");
  EXPECT_INPUT_ERROR(readMeshFile(testData("two_corner_face.obj")), "face 1 (line 6 of");
  EXPECT_INPUT_ERROR(readMeshFile(testData("two_corner_face.obj")), "has 2 corners: a face needs at least 3");
  EXPECT_INPUT_ERROR(readMeshFile(testData("garbage.ply")), "cannot parse");
  EXPECT_INPUT_ERROR(readMeshFile(testData("does_not_exist.obj")), "cannot open");
  EXPECT_INPUT_ERROR(readMeshFile(testData("")), "is a directory, not a mesh file");
  EXPECT_INPUT_ERROR(readMeshFile(testData("tetra.xyz")), "");
}

// OpenMesh's readers keep coordinates in single precision, which would make the 1 cm square 100 km
// from the origin 0.78 cm wide: OBJ and OFF text and PLY double coordinates (ASCII, and binary of both
// byte orders, here with other vertex properties between and after them) are read again in double
// precision.
// A closed mesh scaled to nearly 0 along one direction (its thickness below single precision, 1e-7
// of its size) has its two sides on each other: refused, with the direction, in any orientation. A
// thin one (1e-5) and a flat open sheet are not; a sheet squeezed onto a line is.
TEST(IntakeSuite, ClosedMeshesFlattenedOntoThemselvesAreRefused) {
  EXPECT_INPUT_ERROR(intakeMesh(readMeshFile(testData("flat_closed.obj"))),
                     "the mesh is closed but flat: its thickness along (0, 0, 1) is 1e-09 against a size of 2.83");
  auto box = [](double thickness, double angle) {
    MeshArrays a = readMeshFile(testData("flat_closed.obj"));
    for (auto& p : a.vertices) {
      p[2] = p[2] > 0 ? thickness / 2 : -thickness / 2;
      const double y = p[1], z = p[2];  // turned about the x axis
      p[1] = std::cos(angle) * y - std::sin(angle) * z;
      p[2] = std::sin(angle) * y + std::cos(angle) * z;
    }
    return a;
  };
  EXPECT_INPUT_ERROR(intakeMesh(box(1e-8, 0.7)), "is closed but flat");
  EXPECT_NO_THROW(intakeMesh(box(1e-5, 0.7)));
  MeshArrays far = box(1e-5, 0.7);  // (its moments taken about the origin would cancel)
  for (auto& p : far.vertices) p[0] += 1e9;
  EXPECT_NO_THROW(intakeMesh(far));
  MeshArrays twoParts = box(1e-5, 0.0), flat = box(1e-9, 0.0);
  for (auto p : flat.vertices) twoParts.vertices.push_back({p[0] + 5, p[1], p[2]});
  for (int32_t n : flat.faceSizes) twoParts.faceSizes.push_back(n);
  for (int32_t i : flat.faceIndices) twoParts.faceIndices.push_back(i + 8);
  EXPECT_INPUT_ERROR(intakeMesh(twoParts), "component 1 of the mesh (12 triangles) is closed but flat");
  EXPECT_NO_THROW(intakeMesh(makeSquare(res(2)).arrays));  // flat, with a boundary
  MeshArrays strip = makeSquare(res(4)).arrays;  // squeezed onto a line
  for (auto& p : strip.vertices) p[1] *= 1e-12;
  EXPECT_INPUT_ERROR(intakeMesh(strip), "the mesh is collapsed onto a line: its width across (0, 1, 0) is 1e-12");
}

TEST(IntakeSuite, CoordinatesFarFromTheOriginKeepDoublePrecision) {
  for (const char* name : {"far_square.obj", "far_square.off", "far_square.ply", "far_square_le.ply", "far_square_be.ply"}) {
    const MeshArrays a = readMeshFile(testData(name));
    ASSERT_EQ(a.vertices.size(), 4u) << name;
    EXPECT_EQ(a.vertices[0][0], 100000.001) << name;
    EXPECT_EQ(a.vertices[1][0], 100000.011) << name;
    EXPECT_EQ(a.vertices[2][1], 0.01) << name;
    EXPECT_TRUE(a.readWarnings.empty()) << name;
    const SurfaceMesh s = intakeMesh(a);
    double area = 0;
    for (auto f : s.mesh.faces()) area += s.mesh.calc_face_area(f);
    EXPECT_NEAR(area, 1e-4, 1e-12) << name;
  }
  const MeshArrays tetra = readMeshFile(testData("tetra.ply"));  // float coordinates: as read
  EXPECT_EQ(tetra.vertices[1][0], 1.0);
  EXPECT_TRUE(tetra.readWarnings.empty());
}

// OFF text may have '#' comments, which OpenMesh's reader does not skip (it read no vertex, or a
// face of vertex 1852729632): they are left out before it reads.
TEST(IntakeSuite, OffCommentsAreSkipped) {
  const SurfaceMesh s = intakeMesh(readMeshFile(testData("off_comments.off")));
  const SurfaceMesh plain = intakeMesh(readMeshFile(testData("tetra.off")));
  EXPECT_EQ(s.info.vertices, 4u);
  EXPECT_EQ(s.info.triangles, 4u);
  EXPECT_EQ(s.info.eulerCharacteristic, 2);
  for (auto v : s.mesh.vertices()) EXPECT_EQ(s.mesh.point(v), plain.mesh.point(v));
}

// OpenMesh's PLY reader takes the vertex element first only: with the faces before it, it read no
// vertex, and intake called the mesh empty.
TEST(IntakeSuite, PlyWithTheVerticesAfterTheFacesIsNamed) {
  EXPECT_INPUT_ERROR(readMeshFile(testData("faces_first.ply")), "declares 4 vertices but the PLY reader read 0");
}

// OpenMesh's PLY reader takes a list in the vertex element for scalars, and misreads everything
// after it (the faces then referred to vertex 5 of 4, or had 0 corners); binary integer coordinates
// it does not convert (and says so on stderr); text integer coordinates it reads.
TEST(IntakeSuite, PlyLayoutsTheReaderMisreadsAreNamed) {
  EXPECT_INPUT_ERROR(readMeshFile(testData("vertex_list.ply")), "has a list property ('extra') in its vertex element");
  EXPECT_INPUT_ERROR(readMeshFile(testData("vertex_list_le.ply")), "has a list property ('extra') in its vertex element");
  EXPECT_INPUT_ERROR(readMeshFile(testData("int_coordinates_le.ply")), "has binary int vertex coordinates");
  const MeshArrays integers = readMeshFile(testData("int_coordinates.ply"));
  ASSERT_EQ(integers.vertices.size(), 4u);
  EXPECT_EQ(integers.vertices[2], (std::array<double, 3>{1, 1, 0}));
  EXPECT_EQ(intakeMesh(integers).info.faces, 2u);
}

TEST(IntakeSuite, EmptyFileIsAnEmptyMesh) {
  EXPECT_INPUT_ERROR(intakeMesh(readMeshFile(testData("empty.obj"))), "empty");
}

TEST(IntakeSuite, SafeRepairsAreWarnings) {
  SurfaceMesh s = intakeMesh(readMeshFile(testData("unused_vertex.obj")));
  EXPECT_EQ(s.info.vertices, 3u);
  EXPECT_EQ(s.info.inputVertices, 4u);
  ASSERT_EQ(s.info.warnings.size(), 1u);
  EXPECT_NE(s.info.warnings[0].find("dropped 1 unused"), std::string::npos);
  EXPECT_EQ(s.inputToVertex[3], -1);
  SurfaceMesh stl = intakeMesh(readMeshFile(testData("tetra.stl")));
  EXPECT_EQ(stl.info.vertices, 4u);
}

TEST(IntakeSuite, TopologyStatistics) {
  ShapeOptions o;
  o.resolution = 3;
  SurfaceMesh frame = intakeMesh(makeFrame(o).arrays);
  EXPECT_EQ(frame.info.genus, 1);
  EXPECT_EQ(frame.info.eulerCharacteristic, 0);
  SurfaceMesh square = intakeMesh(makeSquare(o).arrays);
  EXPECT_EQ(square.info.boundaryLoops, 1u);
  EXPECT_EQ(square.info.eulerCharacteristic, 1);
  EXPECT_EQ(square.info.genus, 0);
  SurfaceMesh torus = intakeMesh(makeTorus(2.0, 0.7, o).arrays);
  EXPECT_EQ(torus.info.genus, 1);
  // Two components.
  MeshArrays two = tetra();
  MeshArrays other = tetra();
  for (auto& p : other.vertices) p[0] += 5;
  for (auto& i : other.faceIndices) i += 4;
  two.vertices.insert(two.vertices.end(), other.vertices.begin(), other.vertices.end());
  two.faceSizes.insert(two.faceSizes.end(), other.faceSizes.begin(), other.faceSizes.end());
  two.faceIndices.insert(two.faceIndices.end(), other.faceIndices.begin(), other.faceIndices.end());
  SurfaceMesh s = intakeMesh(two);
  EXPECT_EQ(s.info.components, 2u);
  EXPECT_EQ(s.info.eulerCharacteristic, 4);
  EXPECT_EQ(s.info.genus, 0);
}

TEST(IntakeSuite, SharpEdgesMapToMeshEdges) {
  SurfaceMesh s = intakeMesh(tetra());
  auto edges = sharpEdgesToMeshEdges(s, {{0, 1}, {1, 0}, {2, 3}});
  EXPECT_EQ(edges.size(), 2u);
  EXPECT_INPUT_ERROR(sharpEdgesToMeshEdges(s, {{0, 7}}), "outside");
}

TEST(IntakeSuite, SharedMeshesWhenPresent) {
  const std::string path = sharedMesh("fertility.off");
  if (path.empty()) GTEST_SKIP() << "../shared/meshes not present";
  SurfaceMesh s = intakeMesh(readMeshFile(path));
  EXPECT_EQ(s.info.genus, 4);
  EXPECT_EQ(s.info.triangles, 9000u);
  const std::string beetle = sharedMesh("beetle_coarse.obj");
  if (!beetle.empty()) EXPECT_INPUT_ERROR(intakeMesh(readMeshFile(beetle)), "non-manifold edge");
  const std::string buddha = sharedMesh("buddha.off");
  if (!buddha.empty()) EXPECT_INPUT_ERROR(intakeMesh(readMeshFile(buddha)), "non-manifold vertex");
}

// The split before the field: every edge between two feature vertices that is not a feature itself
// gets a midpoint; the kept edges keep their indices (the sharp edges still name the rims), and each
// triangle knows the intake triangle it lies in, for carrying attributes back.
TEST(IntakeSuite, EdgesBetweenFeatureVerticesAreSplitAtTheirMidpoints) {
  const int segments = 12;
  const Shape cylinder = makeFannedCylinder(segments, 3, 1.0);
  SurfaceMesh s = intakeMesh(cylinder.arrays);
  const SurfaceMesh before = s;
  const std::vector<int> sharp = sharpEdgesToMeshEdges(s, cylinder.sharpEdges);
  const size_t split = splitEdgesBetweenFeatures(s, sharp, FeatureOptions{});
  EXPECT_EQ(split, size_t(2 * (segments - 3)));  // each cap's inner fan edges
  EXPECT_EQ(s.info.featureSplitEdges, split);
  EXPECT_EQ(s.mesh.n_vertices(), before.mesh.n_vertices() + split);
  EXPECT_EQ(s.mesh.n_faces(), before.mesh.n_faces() + 2 * split);
  ASSERT_EQ(s.intakeTriangle.size(), s.mesh.n_faces());
  ASSERT_EQ(s.triangleToInputFace.size(), s.mesh.n_faces());
  EXPECT_EQ(std::count(s.vertexToInput.begin(), s.vertexToInput.end(), -1), std::ptrdiff_t(split));
  for (int e : sharp) {  // still the rim edges: both ends at z = 0 or both at z = 1, on the unit circle
    const auto edge = OpenMesh::make_smart(s.mesh.edge_handle(e), s.mesh);
    const Vec3 a = s.mesh.point(edge.v0()), b = s.mesh.point(edge.v1());
    EXPECT_EQ(a[2], b[2]);
    EXPECT_NEAR(a[0] * a[0] + a[1] * a[1], 1.0, 1e-12);
    EXPECT_NEAR(b[0] * b[0] + b[1] * b[1], 1.0, 1e-12);
  }
  // Nothing left to split, and the area is the same.
  const Features features = detectFeatures(s.mesh, sharp, FeatureOptions{});
  std::vector<char> onFeature(s.mesh.n_vertices(), 0);
  for (auto e : s.mesh.edges())
    if (features.isFeatureEdge[e.idx()]) onFeature[e.v0().idx()] = onFeature[e.v1().idx()] = 1;
  for (auto e : s.mesh.edges())
    EXPECT_FALSE(!features.isFeatureEdge[e.idx()] && onFeature[e.v0().idx()] && onFeature[e.v1().idx()])
        << "edge " << e.idx() << " joins two feature vertices";
  double areaBefore = 0, areaAfter = 0;
  for (auto f : before.mesh.faces()) areaBefore += before.mesh.calc_face_area(f);
  for (auto f : s.mesh.faces()) areaAfter += s.mesh.calc_face_area(f);
  EXPECT_NEAR(areaAfter, areaBefore, 1e-12 * areaBefore);
  // Each triangle lies in its intake triangle: its vertices are convex combinations of that one's.
  for (auto f : s.mesh.faces()) {
    const auto& t = s.intakeTriangle[f.idx()];
    const Vec3 p0 = before.mesh.point(OpenMesh::VertexHandle(t[0])), e1 = before.mesh.point(OpenMesh::VertexHandle(t[1])) - p0,
               e2 = before.mesh.point(OpenMesh::VertexHandle(t[2])) - p0;
    const Vec3 n = cross(e1, e2);
    for (auto v : s.mesh.fv_range(f)) {
      const Vec3 x = s.mesh.point(v) - p0;
      EXPECT_NEAR(dot(x, n), 0.0, 1e-12) << "face " << f.idx();
      const double a = dot(cross(x, e2), n) / n.sqrnorm(), b = dot(cross(e1, x), n) / n.sqrnorm();
      EXPECT_GE(a, -1e-12);
      EXPECT_GE(b, -1e-12);
      EXPECT_LE(a + b, 1 + 1e-12) << "face " << f.idx();
    }
  }
  // A flat square's corner triangles have two boundary edges; their third edge joins two boundary
  // vertices and is split. A pure quad grid is left alone.
  SurfaceMesh square = intakeMesh(makeSquare(res(4)).arrays);
  EXPECT_GT(splitEdgesBetweenFeatures(square, {}, FeatureOptions{}), 0u);
  ShapeOptions quads = res(4);
  quads.quads = true;
  SurfaceMesh quadGrid = intakeMesh(makeSquare(quads).arrays);
  EXPECT_EQ(splitEdgesBetweenFeatures(quadGrid, {}, FeatureOptions{}), 0u);
  EXPECT_TRUE(quadGrid.intakeTriangle.empty());
}

// A region between creases must hold the index its sides leave it (4 chi minus the corners' quarter
// turns): a disc inside a round sharp rim +4 quarter turns, i.e. four +1/4 singularities. Fanned from
// one centre vertex it has room for one, which the field then makes +4/4 (valence 0); its spokes are
// split, which gives it 1 + segments inner vertices. Regions with room are left alone.
TEST(IntakeSuite, RegionsBetweenCreasesShortOfInnerVerticesAreRefined) {
  const int segments = 12;
  const Shape cylinder = makeFannedCylinder(segments, 3, 1.0, 0.0, true);
  SurfaceMesh s = intakeMesh(cylinder.arrays);
  const std::vector<int> sharp = sharpEdgesToMeshEdges(s, cylinder.sharpEdges);
  EXPECT_EQ(splitEdgesBetweenFeatures(s, sharp, FeatureOptions{}), 0u);  // no edge joins two rim vertices
  const SurfaceMesh before = s;
  const size_t split = splitRegionsShortOfVertices(s, sharp, FeatureOptions{});
  EXPECT_EQ(split, size_t(2 * segments));  // the spokes of both caps, once
  EXPECT_EQ(s.info.regionSplitEdges, split);
  EXPECT_EQ(s.mesh.n_vertices(), before.mesh.n_vertices() + split);
  ASSERT_EQ(s.intakeTriangle.size(), s.mesh.n_faces());
  double areaBefore = 0, areaAfter = 0;
  for (auto f : before.mesh.faces()) areaBefore += before.mesh.calc_face_area(f);
  for (auto f : s.mesh.faces()) areaAfter += s.mesh.calc_face_area(f);
  EXPECT_NEAR(areaAfter, areaBefore, 1e-12 * areaBefore);
  for (int e : sharp) {  // the rims are still the sharp edges
    const auto edge = OpenMesh::make_smart(s.mesh.edge_handle(e), s.mesh);
    EXPECT_EQ(s.mesh.point(edge.v0())[2], s.mesh.point(edge.v1())[2]);
  }
  EXPECT_EQ(splitRegionsShortOfVertices(s, sharp, FeatureOptions{}), 0u);  // nothing short any more

  // Room enough: a cube's faces (four right-angled corners each: index 0), a sphere (+8, hundreds of
  // vertices), a flat square (its corners), the rim-fanned cylinder once its rim edges are split.
  const Shape cube = makeCube(res(2));
  SurfaceMesh cubeSurface = intakeMesh(cube.arrays);
  EXPECT_EQ(splitRegionsShortOfVertices(cubeSurface, sharpEdgesToMeshEdges(cubeSurface, cube.sharpEdges), FeatureOptions{}), 0u);
  SurfaceMesh sphere = intakeMesh(makeSphere(res(4)).arrays);
  EXPECT_EQ(splitRegionsShortOfVertices(sphere, {}, FeatureOptions{}), 0u);
  SurfaceMesh square = intakeMesh(makeSquare(res(4)).arrays);
  EXPECT_EQ(splitRegionsShortOfVertices(square, {}, FeatureOptions{}), 0u);
  const Shape rimFanned = makeFannedCylinder(segments, 3, 1.0);
  SurfaceMesh rimSurface = intakeMesh(rimFanned.arrays);
  const std::vector<int> rimSharp = sharpEdgesToMeshEdges(rimSurface, rimFanned.sharpEdges);
  splitEdgesBetweenFeatures(rimSurface, rimSharp, FeatureOptions{});
  EXPECT_EQ(splitRegionsShortOfVertices(rimSurface, rimSharp, FeatureOptions{}), 0u);
}

namespace {
// Checks the rules of the angle's noise (features.cpp, dropAngleNoise) against the raw angle test:
// only edges above the angle are dropped; no sliver with three sharp edges is left, nor a dangling
// chain of at most two edges hanging from a junction.
void expectAngleNoiseRules(const TriMesh& mesh, const Features& features, double angleDeg) {
  std::vector<int> degree(mesh.n_vertices(), 0);
  size_t dropped = 0;
  for (auto e : mesh.edges()) {
    const bool above = !e.is_boundary() && std::abs(dihedralAngle(mesh, e)) > angleDeg * M_PI / 180;
    if (features.isAngleNoise[e.idx()]) {
      EXPECT_TRUE(above) << "edge " << e.idx() << " dropped but not above the angle";
      EXPECT_FALSE(features.isFeatureEdge[e.idx()]);
      ++dropped;
    } else if (above) {
      EXPECT_TRUE(features.isSharpEdge[e.idx()]) << "edge " << e.idx() << " above the angle is not sharp";
    }
    if (features.isFeatureEdge[e.idx()]) ++degree[e.v0().idx()], ++degree[e.v1().idx()];
  }
  EXPECT_EQ(dropped, features.angleNoise);
  for (auto f : mesh.faces()) {
    int sharp = 0;
    double widest = 0;
    for (auto h : f.halfedges()) {
      sharp += features.isFeatureEdge[h.edge().idx()];
      widest = std::max(widest, cornerAngle(mesh, h));
    }
    EXPECT_FALSE(sharp == 3 && widest > 150 * M_PI / 180) << "sliver " << f.idx() << " left with three sharp edges";
  }
  for (auto v : mesh.vertices()) {
    if (degree[v.idx()] != 1) continue;
    int edges = 0;
    OpenMesh::SmartVertexHandle at = v;
    OpenMesh::SmartEdgeHandle from;
    do {
      OpenMesh::SmartEdgeHandle next;
      for (auto e : at.edges())
        if (features.isFeatureEdge[e.idx()] && e != from) next = e;
      ++edges;
      from = next;
      at = next.v0() == at ? next.v1() : next.v0();
    } while (degree[at.idx()] == 2 && edges < 3);
    EXPECT_FALSE(edges <= 2 && degree[at.idx()] >= 3)
        << "a spur of " << edges << " edges is left at vertex " << v.idx();
  }
}
}  // namespace

// Sharp by angle: a sliver lying along a crease, all three edges above the angle, keeps only its
// long edge (the crease); short chains hanging from a junction are dropped. The user's own sharp
// edges stay.
TEST(IntakeSuite, AngleNoiseAlongCreasesIsLeftOut) {
  // A cube with a sliver in one of its edges: C a hair outside the midpoint of the crease AB.
  Shape cube = makeCube(res(4));
  MeshArrays& a = cube.arrays;
  const auto [A, B] = cube.sharpEdges[0];
  std::vector<int> sides;  // the two triangles at AB
  for (size_t f = 0; f < a.numFaces(); ++f) {
    int hits = 0;
    for (int k = 0; k < 3; ++k) hits += a.faceIndices[3 * f + k] == A || a.faceIndices[3 * f + k] == B;
    if (hits == 2) sides.push_back(int(f));
  }
  ASSERT_EQ(sides.size(), 2u);
  auto point = [&](int v) { return Vec3(a.vertices[v][0], a.vertices[v][1], a.vertices[v][2]); };
  auto normal = [&](int f) {
    const int* t = &a.faceIndices[3 * f];
    return cross(point(t[1]) - point(t[0]), point(t[2]) - point(t[0])).normalized();
  };
  const Vec3 out = (normal(sides[0]) + normal(sides[1])).normalized();
  const Vec3 c = 0.5 * (point(A) + point(B)) + 0.02 * (point(B) - point(A)).norm() * out;
  const int C = int(a.vertices.size());
  a.vertices.push_back({c[0], c[1], c[2]});
  // The side where AB runs B -> A gets the sliver (B, A, C) and is split at C into (C, A, Y), (B, C, Y).
  int q = -1, rot = 0;
  for (int f : sides)
    for (int k = 0; k < 3; ++k)
      if (a.faceIndices[3 * f + k] == B && a.faceIndices[3 * f + (k + 1) % 3] == A) q = f, rot = k;
  ASSERT_GE(q, 0);
  const int Y = a.faceIndices[3 * q + (rot + 2) % 3];
  a.faceIndices[3 * q] = C, a.faceIndices[3 * q + 1] = A, a.faceIndices[3 * q + 2] = Y;
  for (int v : {B, C, Y, B, A, C}) a.faceIndices.push_back(v);
  a.faceSizes.insert(a.faceSizes.end(), {3, 3});
  SurfaceMesh s = intakeMesh(a);
  FeatureOptions byAngle;
  byAngle.sharpAngleDeg = 30;
  const Features features = detectFeatures(s.mesh, {}, byAngle);
  EXPECT_EQ(features.angleNoise, 2u);  // CA and CB
  EXPECT_EQ(features.angleSharp, cube.sharpEdges.size());  // the cube's creases, AB among them
  for (int e : sharpEdgesToMeshEdges(s, {{A, B}})) EXPECT_TRUE(features.isSharpEdge[e]);
  for (int e : sharpEdgesToMeshEdges(s, {{A, C}, {C, B}})) EXPECT_TRUE(features.isAngleNoise[e]);
  expectAngleNoiseRules(s.mesh, features, 30);
  // Marked by the user, they are kept; nothing is noise.
  const Features marked = detectFeatures(s.mesh, sharpEdgesToMeshEdges(s, {{A, C}, {C, B}}), byAngle);
  EXPECT_EQ(marked.angleNoise, 0u);
  EXPECT_EQ(marked.userSharp + marked.angleSharp, cube.sharpEdges.size() + 2);
  // The feature splits leave the dropped edges whole, so the same ones are dropped after them.
  SurfaceMesh split = s;
  splitEdgesBetweenFeatures(split, {}, byAngle);
  splitRegionsShortOfVertices(split, {}, byAngle);
  const Features after = detectFeatures(split.mesh, {}, byAngle);
  EXPECT_EQ(after.angleNoise, 2u);
  EXPECT_EQ(after.angleSharp, cube.sharpEdges.size());

  // Block (a CAD part's tessellation) at 30 degrees: slivers and spurs along its rims.
  const std::string block = sharedMesh("block.off");
  if (block.empty()) GTEST_SKIP() << "../shared/meshes not present";
  SurfaceMesh b = intakeMesh(readMeshFile(block));
  const Features blockFeatures = detectFeatures(b.mesh, {}, byAngle);
  EXPECT_GT(blockFeatures.angleNoise, 60u);
  EXPECT_EQ(blockFeatures.angleSharp + blockFeatures.angleNoise, 728u);
  expectAngleNoiseRules(b.mesh, blockFeatures, 30);
}
