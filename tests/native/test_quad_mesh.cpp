// The quad mesh made from a layout (quad_mesh.h): conforming, on the surface, of the input's topology.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "quadmatch/pipeline.h"
#include "quadmatch/quad_mesh.h"
#include "quadmatch/shapes.h"
#include "test_helpers.h"

using namespace quadmatch;

namespace {

LayoutResult layoutOf(const Shape& shape, bool sharp) {
  SurfaceMesh surface = intakeMesh(shape.arrays);
  const std::vector<int> sharpEdges = sharp ? sharpEdgesToMeshEdges(surface, shape.sharpEdges) : std::vector<int>{};
  const LayoutOptions options;
  prepareSurface(surface, sharpEdges, options);
  LayoutResult result;
  runLayout(surface, sharpEdges, options, Context{}, result);
  return result;
}

QuadMesh quadMeshOf(const PatchLayout& layout, double quadSize) {
  QuadMeshOptions options;
  options.quadSize = quadSize;
  return extractQuadMesh(layout, options);
}

/// Valence of every vertex, counted from the quads' undirected edges.
std::vector<int> valences(const QuadMesh& q) {
  std::set<std::pair<int, int>> edges;
  for (const auto& quad : q.quads)
    for (int k = 0; k < 4; ++k) edges.insert(std::minmax(quad[k], quad[(k + 1) % 4]));
  std::vector<int> valence(q.points.size(), 0);
  for (const auto& [a, b] : edges) {
    ++valence[size_t(a)];
    ++valence[size_t(b)];
  }
  return valence;
}

/// How far each point lies from the face of the split mesh it names (0: on it, in it): the largest
/// distance to the face's plane plus how far outside its corners' barycentric weights go.
double farthestFromItsFace(const QuadMesh& q, const PatchLayout& layout) {
  double worst = 0;
  for (size_t v = 0; v < q.points.size(); ++v) {
    if (q.faceOfPoint[v] < 0) return 1e300;
    std::array<Vec3, 3> c;
    int k = 0;
    for (auto w : layout.mesh.fv_range(OpenMesh::FaceHandle(q.faceOfPoint[v]))) c[k++] = layout.mesh.point(w);
    const Vec3 n = cross(c[1] - c[0], c[2] - c[0]);
    const double area = n.norm();
    double outside = std::abs(dot(q.points[v] - c[0], n / area));
    for (int i = 0; i < 3; ++i)
      outside += std::max(0.0, -dot(cross(c[(i + 2) % 3] - c[(i + 1) % 3], q.points[v] - c[(i + 1) % 3]), n) / (area * area));
    worst = std::max(worst, outside);
  }
  return worst;
}

double quadArea(const QuadMesh& q, size_t k) {
  const auto& c = q.quads[k];
  return 0.5 * cross(q.points[size_t(c[2])] - q.points[size_t(c[0])], q.points[size_t(c[3])] - q.points[size_t(c[1])]).norm();
}

}  // namespace

TEST(QuadMeshSuite, CubeBecomesSixGridsOfSquaresOnItsFaces) {
  const LayoutResult r = layoutOf(makeCube(res(4, true)), true);
  ASSERT_TRUE(r.patches && r.patches->valid);
  // Each face: 1 / h = 57.7 parametric units, 58 quads a side at quad size 1, 29 at 2, 1 at 100.
  for (const auto& [size, side] : std::vector<std::pair<double, int>>{{1.0, 58}, {2.0, 29}, {100.0, 1}}) {
    const QuadMesh q = quadMeshOf(*r.patches, size);
    EXPECT_EQ(q.quads.size(), size_t(6 * side * side)) << size;
    EXPECT_EQ(q.points.size(), size_t(6 * side * side + 2)) << size;  // Euler: V - E + F = 2
    EXPECT_EQ(q.eulerCharacteristic, 2) << size;
    EXPECT_EQ(q.boundaryEdges, 0u) << size;
    EXPECT_EQ(q.nonManifoldEdges, 0u) << size;
    EXPECT_EQ(q.pointsNotCovered, 0u) << size;
    EXPECT_EQ(q.flippedQuads, 0u) << size;
    // Squares: every corner a right angle, every quad 1 / side^2 of its face.
    EXPECT_LT(q.angleDeviationP95Deg, 1e-6) << size;
    EXPECT_GT(q.minAngleDeg, 90 - 1e-6) << size;
    for (size_t k = 0; k < q.quads.size(); ++k) ASSERT_NEAR(quadArea(q, k), 1.0 / (side * side), 1e-9) << size;
    // On the cube's surface, and the 8 cube corners are its only irregular vertices (valence 3).
    std::vector<int> valence = valences(q);
    size_t three = 0;
    for (size_t v = 0; v < q.points.size(); ++v) {
      const Vec3& x = q.points[v];
      double toSurface = 1.0;
      for (int c = 0; c < 3; ++c) {
        EXPECT_GE(x[c], -1e-12);
        EXPECT_LE(x[c], 1 + 1e-12);
        toSurface = std::min({toSurface, std::abs(x[c]), std::abs(1 - x[c])});
      }
      EXPECT_LT(toSurface, 1e-12);
      if (side > 1) EXPECT_TRUE(valence[v] == 4 || valence[v] == 3) << valence[v];
      three += valence[v] == 3;
    }
    EXPECT_EQ(three, 8u);
    EXPECT_EQ(q.irregularVertices, 8u);
    // Every point names a face it lies on (for carrying the input's per-vertex data over).
    ASSERT_EQ(q.faceOfPoint.size(), q.points.size());
    EXPECT_LT(farthestFromItsFace(q, *r.patches), 1e-9) << size;
    // Every quad lies over a face of its own patch, on the same side of the cube (the face under its
    // centre, for carrying the input's per-face data over), and faces outwards as they do.
    ASSERT_EQ(q.faceOfQuad.size(), q.quads.size());
    for (size_t k = 0; k < q.quads.size(); ++k) {
      const int f = q.faceOfQuad[k];
      ASSERT_GE(f, 0);
      EXPECT_EQ(r.patches->patchOfFace[size_t(f)], q.patchOfQuad[k]);
      const auto& c = q.quads[k];
      const Vec3 n = cross(q.points[size_t(c[2])] - q.points[size_t(c[0])], q.points[size_t(c[3])] - q.points[size_t(c[1])]);
      EXPECT_GT(dot(n.normalized(), r.patches->mesh.calc_face_normal(OpenMesh::FaceHandle(f))), 1 - 1e-9);
    }
    for (const auto& quad : q.quads) {
      const Vec3 centre = 0.25 * (q.points[size_t(quad[0])] + q.points[size_t(quad[1])] + q.points[size_t(quad[2])] +
                                  q.points[size_t(quad[3])]);
      const Vec3 n = cross(q.points[size_t(quad[2])] - q.points[size_t(quad[0])],
                           q.points[size_t(quad[3])] - q.points[size_t(quad[1])]);
      ASSERT_GT(dot(n, centre - Vec3(0.5, 0.5, 0.5)), 0);
    }
  }
}

// One patch glued to itself along both pairs of its sides: the grid closes up into a torus, all of
// whose vertices are regular.
TEST(QuadMeshSuite, TorusPatchClosesUpIntoARegularQuadMesh) {
  const LayoutResult r = layoutOf(makeTorus(2.0, 0.7, res(8)), false);
  ASSERT_TRUE(r.patches && r.patches->valid);
  ASSERT_EQ(r.patches->patches, 1u);
  const QuadMesh q = quadMeshOf(*r.patches, 4.0);
  EXPECT_GT(q.quads.size(), 20u);
  EXPECT_EQ(q.points.size(), q.quads.size());  // V - E + F = 0 with E = 2 F
  EXPECT_EQ(q.eulerCharacteristic, 0);
  EXPECT_EQ(q.boundaryEdges, 0u);
  EXPECT_EQ(q.nonManifoldEdges, 0u);
  EXPECT_EQ(q.irregularVertices, 0u);
  EXPECT_EQ(q.flippedQuads, 0u);
  for (int valence : valences(q)) EXPECT_EQ(valence, 4);
}

// Blender's UV sphere stretched threefold (an object scaled (3, 1, 1) in the add-on): a long patch
// keeps its projective map there, whose sides are not straight in uv, and grid points along a side
// fell just outside its UV triangles (points at the origin, a hole). The points on the sides are put
// along the sides themselves, as the neighbour across puts them.
TEST(QuadMeshSuite, StretchedSphereGivesAClosedQuadMesh) {
  Shape sphere;  // (Blender's, exported with the scale applied)
  sphere.arrays = readMeshFile(testData("stretched_uv_sphere.obj"));
  const LayoutResult r = layoutOf(sphere, false);
  ASSERT_TRUE(r.patches && r.patches->valid);
  for (double size : {1.0, 2.0, 5.0}) {
    const QuadMesh q = quadMeshOf(*r.patches, size);
    EXPECT_EQ(q.eulerCharacteristic, 2) << size;
    EXPECT_EQ(q.boundaryEdges, 0u) << size;
    EXPECT_EQ(q.nonManifoldEdges, 0u) << size;
    EXPECT_EQ(q.degenerateQuads, 0u) << size;
    EXPECT_EQ(q.flippedQuads, 0u) << size;
    EXPECT_EQ(q.irregularVertices, 8u) << size;
    EXPECT_LT(farthestFromItsFace(q, *r.patches), 1e-9) << size;
  }
}

// A flat L with boundary: its three rectangles tile it exactly, the boundary stays open.
TEST(QuadMeshSuite, LShapeIsTiledByThreeGridsThatMeetAlongTheirSides) {
  const LayoutResult r = layoutOf(makeLShape(res(4)), false);
  ASSERT_TRUE(r.patches && r.patches->valid);
  ASSERT_EQ(r.patches->patches, 3u);
  const QuadMesh q = quadMeshOf(*r.patches, 1.0);
  EXPECT_EQ(q.eulerCharacteristic, 1);
  EXPECT_EQ(q.nonManifoldEdges, 0u);
  EXPECT_EQ(q.flippedQuads, 0u);
  EXPECT_EQ(q.irregularVertices, 0u);
  // On the boundary: valence 2 at the five convex corners, 4 at the concave one, 3 elsewhere.
  std::map<int, size_t> boundaryValences;
  const std::vector<int> valence = valences(q);
  std::set<int> onBoundary;
  {
    std::map<std::pair<int, int>, int> uses;
    for (const auto& quad : q.quads)
      for (int k = 0; k < 4; ++k) ++uses[std::minmax(quad[k], quad[(k + 1) % 4])];
    for (const auto& [edge, count] : uses)
      if (count == 1) onBoundary.insert({edge.first, edge.second});
  }
  for (int v : onBoundary) ++boundaryValences[valence[size_t(v)]];
  EXPECT_EQ(boundaryValences[2], 5u);
  EXPECT_EQ(boundaryValences[4], 1u);
  EXPECT_EQ(boundaryValences[2] + boundaryValences[3] + boundaryValences[4], onBoundary.size());
  double total = 0;
  for (size_t k = 0; k < q.quads.size(); ++k) total += quadArea(q, k);
  EXPECT_NEAR(total, 3.0, 1e-9);
  for (const Vec3& x : q.points) EXPECT_NEAR(x[2], 0.0, 1e-12);
  // The boundary: the L's perimeter of 8, in edges of the grid's spacing (no edge inside it is open).
  double perimeter = 0;
  std::map<std::pair<int, int>, int> uses;
  for (const auto& quad : q.quads)
    for (int k = 0; k < 4; ++k) ++uses[std::minmax(quad[k], quad[(k + 1) % 4])];
  size_t open = 0;
  for (const auto& [edge, count] : uses)
    if (count == 1) {
      ++open;
      perimeter += (q.points[size_t(edge.first)] - q.points[size_t(edge.second)]).norm();
    }
  EXPECT_EQ(open, q.boundaryEdges);
  EXPECT_NEAR(perimeter, 8.0, 1e-9);
}

// Two squares touching at one corner, each its own vertex there (as the Beetle has two boundary
// vertices at one point): joined by position, the corner would become one vertex of both, a bowtie.
TEST(QuadMeshSuite, DistinctVerticesAtOnePointStayDistinct) {
  Shape squares = makeSquare(res(4));
  const Shape other = makeSquare(res(4));
  const int32_t offset = int32_t(squares.arrays.vertices.size());
  for (auto v : other.arrays.vertices) squares.arrays.vertices.push_back({v[0] + 1, v[1] + 1, v[2]});
  squares.arrays.faceSizes.insert(squares.arrays.faceSizes.end(), other.arrays.faceSizes.begin(),
                                  other.arrays.faceSizes.end());
  for (int32_t i : other.arrays.faceIndices) squares.arrays.faceIndices.push_back(i + offset);
  const LayoutResult r = layoutOf(squares, false);
  ASSERT_TRUE(r.patches && r.patches->valid);
  ASSERT_EQ(r.patches->patches, 2u);
  const QuadMesh q = quadMeshOf(*r.patches, 5.0);  // a square is 35.4 units (h of the pair): 7 x 7 quads each
  EXPECT_EQ(q.quads.size(), 2u * 7 * 7);
  EXPECT_EQ(q.points.size(), 2u * 8 * 8);
  EXPECT_EQ(q.eulerCharacteristic, 2);
  EXPECT_EQ(q.boundaryEdges, 2u * 4 * 7);
  for (int valence : valences(q)) EXPECT_LE(valence, 4);
}

// The checks can fail: a patch whose grid is not the size of its neighbours' leaves its points
// along their common sides unwelded, open edges inside a closed surface.
TEST(QuadMeshSuite, GridsOfDifferentSizesAlongACommonSideAreReportedAsOpenEdges) {
  const LayoutResult r = layoutOf(makeCube(res(4, true)), true);
  ASSERT_TRUE(r.patches && r.patches->valid);
  PatchLayout skewed = *r.patches;
  skewed.patchChainLength[0][0] += 3;
  const QuadMesh q = quadMeshOf(skewed, 1.0);
  EXPECT_GT(q.boundaryEdges, 0u);
  EXPECT_NE(q.eulerCharacteristic, 2);
}

TEST(QuadMeshSuite, InvalidLayoutsAndQuadSizesAreInputErrors) {
  const LayoutResult r = layoutOf(makeCube(res(4, true)), true);
  ASSERT_TRUE(r.patches && r.patches->valid);
  EXPECT_INPUT_ERROR(quadMeshOf(*r.patches, 0.0), "quad size must be a positive number");
  EXPECT_INPUT_ERROR(quadMeshOf(*r.patches, -1.0), "quad size must be a positive number");
  QuadMeshOptions few;
  few.maxQuads = 1000;
  EXPECT_INPUT_ERROR(extractQuadMesh(*r.patches, few), "gives 20184 quads, more than 1000: choose a larger quad size");
  PatchLayout invalid = *r.patches;
  invalid.valid = false;
  EXPECT_INPUT_ERROR(quadMeshOf(invalid, 1.0), "no quad mesh: the layout is not valid");
}
