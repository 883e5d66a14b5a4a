// Shared helpers for the native tests.
#pragma once
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <filesystem>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "quadmatch/errors.h"
#include "quadmatch/shapes.h"

#define EXPECT_INPUT_ERROR(statement, fragment)                                                   \
  do {                                                                                            \
    try {                                                                                         \
      statement;                                                                                  \
      ADD_FAILURE() << "expected InputError containing '" << (fragment) << "'";                  \
    } catch (const quadmatch::InputError& e) {                                                    \
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << "message: " << e.what(); \
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "message is not one line"; \
    }                                                                                             \
  } while (0)

inline std::string testData(const std::string& name) { return std::string(QUADMATCH_TEST_DATA) + "/" + name; }

/// Path of a mesh in ../shared/meshes, or "" when the folder is absent (tests then skip).
inline std::string sharedMesh(const std::string& name) {
  std::string path = std::string(QUADMATCH_SHARED_MESHES) + "/" + name;
  return std::filesystem::exists(path) ? path : std::string();
}

/// Shape options for the analytic test meshes.
inline quadmatch::ShapeOptions res(int n, bool randomDiagonals = false, double jitter = 0.0) {
  quadmatch::ShapeOptions o;
  o.resolution = n;
  o.randomDiagonals = randomDiagonals;
  o.jitter = jitter;
  return o;
}

/// Appends the triangle (x, y, z), counter-clockwise, to the mesh arrays.
inline void addTriangle(quadmatch::MeshArrays& a, int x, int y, int z) {
  a.faceSizes.push_back(3);
  a.faceIndices.insert(a.faceIndices.end(), {x, y, z});
}

/// The same surface with its vertices and faces in another order (a seeded shuffle; each face keeps
/// its corners' cyclic order), as another exporter or an edit in Blender may leave it.
inline quadmatch::MeshArrays reordered(const quadmatch::MeshArrays& in, unsigned seed) {
  std::mt19937 random(seed);
  std::vector<int> newIndex(in.vertices.size());
  std::iota(newIndex.begin(), newIndex.end(), 0);
  std::shuffle(newIndex.begin(), newIndex.end(), random);
  quadmatch::MeshArrays out;
  out.vertices.resize(in.vertices.size());
  for (size_t v = 0; v < in.vertices.size(); ++v) out.vertices[newIndex[v]] = in.vertices[v];
  std::vector<size_t> start(in.faceSizes.size() + 1, 0);
  for (size_t f = 0; f < in.faceSizes.size(); ++f) start[f + 1] = start[f] + size_t(in.faceSizes[f]);
  std::vector<size_t> faceOrder(in.faceSizes.size());
  std::iota(faceOrder.begin(), faceOrder.end(), 0);
  std::shuffle(faceOrder.begin(), faceOrder.end(), random);
  for (size_t f : faceOrder) {
    out.faceSizes.push_back(in.faceSizes[f]);
    const int n = in.faceSizes[f], first = int(random() % unsigned(n));  // and another first corner
    for (int k = 0; k < n; ++k) out.faceIndices.push_back(newIndex[in.faceIndices[start[f] + size_t((first + k) % n)]]);
  }
  return out;
}

/// Its mirror image (x negated, every face's corners reversed so that it still faces outwards), as
/// Blender's Mirror modifier or a negative scale applied leaves it.
inline quadmatch::MeshArrays mirrored(const quadmatch::MeshArrays& in) {
  quadmatch::MeshArrays out = in;
  for (auto& p : out.vertices) p[0] = -p[0];
  size_t at = 0;
  for (int32_t n : out.faceSizes) {
    std::reverse(out.faceIndices.begin() + long(at), out.faceIndices.begin() + long(at + size_t(n)));
    at += size_t(n);
  }
  return out;
}

// A UV sphere as Blender's "Add > UV Sphere" makes it: `segments` meridians, `rings` bands, a vertex
// at each pole with a fan of thin triangles, the other bands as quads split along one diagonal.
inline quadmatch::Shape makeUVSphere(int segments, int rings) {
  quadmatch::Shape shape;
  auto& a = shape.arrays;
  a.vertices.push_back({0, 0, 1});
  for (int j = 1; j < rings; ++j)
    for (int i = 0; i < segments; ++i) {
      const double theta = M_PI * j / rings, phi = 2 * M_PI * i / segments;
      a.vertices.push_back({std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)});
    }
  a.vertices.push_back({0, 0, -1});
  const int south = int(a.vertices.size()) - 1;
  auto at = [&](int j, int i) { return 1 + (j - 1) * segments + (i % segments); };
  auto triangle = [&](int x, int y, int z) { addTriangle(a, x, y, z); };
  for (int i = 0; i < segments; ++i) triangle(0, at(1, i), at(1, i + 1));
  for (int j = 1; j < rings - 1; ++j)
    for (int i = 0; i < segments; ++i) {
      triangle(at(j, i), at(j + 1, i), at(j + 1, i + 1));
      triangle(at(j, i), at(j + 1, i + 1), at(j, i + 1));
    }
  for (int i = 0; i < segments; ++i) triangle(south, at(rings - 1, i + 1), at(rings - 1, i));
  return shape;
}

// A flat right triangle (0,0), (width,0), (0,1) with a barycentric grid of n cells per side: its
// corner at (width,0) is atan(1/width) (30 degrees for width sqrt 3), the one at (0,1) the rest.
inline quadmatch::Shape makeFlatTriangle(double width, int n) {
  quadmatch::Shape shape;
  auto& a = shape.arrays;
  auto at = [n](int i, int j) { return i * (n + 1) - i * (i - 1) / 2 + j; };  // row i holds n + 1 - i vertices
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n - i; ++j) a.vertices.push_back({width * i / n, double(j) / n, 0.0});
  auto triangle = [&](int x, int y, int z) { addTriangle(a, x, y, z); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n - i; ++j) {
      triangle(at(i, j), at(i + 1, j), at(i, j + 1));
      if (i + j + 1 < n) triangle(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
    }
  return shape;
}

// A flat unit disk as a polar grid: a centre vertex (input index 0), `rings` rings of `spokes`
// vertices each (ring j at radius j / rings, vertex i at angle 360 i / spokes degrees), the centre's
// fan and the bands between rings split along one diagonal, so every spoke is a chain of edges.
// `sharpSpokes` lists the spokes to mark sharp, from the centre to the rim.
inline quadmatch::Shape makePolarDisk(int spokes, int rings, const std::vector<int>& sharpSpokes) {
  quadmatch::Shape shape;
  auto& a = shape.arrays;
  a.vertices.push_back({0, 0, 0});
  for (int j = 1; j <= rings; ++j)
    for (int i = 0; i < spokes; ++i) {
      const double r = double(j) / rings, phi = 2 * M_PI * i / spokes;
      a.vertices.push_back({r * std::cos(phi), r * std::sin(phi), 0.0});
    }
  auto at = [&](int j, int i) { return j == 0 ? 0 : 1 + (j - 1) * spokes + (i % spokes); };
  auto triangle = [&](int x, int y, int z) { addTriangle(a, x, y, z); };
  for (int i = 0; i < spokes; ++i) triangle(0, at(1, i), at(1, i + 1));
  for (int j = 1; j < rings; ++j)
    for (int i = 0; i < spokes; ++i) {
      triangle(at(j, i), at(j + 1, i), at(j + 1, i + 1));
      triangle(at(j, i), at(j + 1, i + 1), at(j, i + 1));
    }
  for (int i : sharpSpokes)
    for (int j = 0; j < rings; ++j) shape.sharpEdges.push_back({at(j, i), at(j + 1, i)});
  return shape;
}

// A closed cylinder of radius 1 as a CAD exporter tessellates it: `rings` bands of `segments` quads
// split along one diagonal, and each end disc fanned from one of its rim vertices, with no vertex
// inside (every cap triangle has its three vertices on the rim). The two rims are marked sharp. With
// a `bulge` (and an even number of rings) it is a barrel of two frustums, radius 1 + bulge at its
// middle ring, whose crease there is marked sharp too. With `centreFans` each disc is fanned from a
// vertex at its centre instead (its only vertex inside).
inline quadmatch::Shape makeFannedCylinder(int segments, int rings, double height, double bulge = 0.0,
                                           bool centreFans = false) {
  quadmatch::Shape shape;
  auto& a = shape.arrays;
  for (int j = 0; j <= rings; ++j)
    for (int i = 0; i < segments; ++i) {
      const double phi = 2 * M_PI * i / segments;
      const double r = 1.0 + bulge * (1.0 - std::abs(2.0 * j / rings - 1.0));
      a.vertices.push_back({r * std::cos(phi), r * std::sin(phi), height * j / rings});
    }
  auto at = [&](int j, int i) { return j * segments + i % segments; };
  for (int j = 0; j < rings; ++j)
    for (int i = 0; i < segments; ++i) {
      addTriangle(a, at(j, i), at(j, i + 1), at(j + 1, i + 1));
      addTriangle(a, at(j, i), at(j + 1, i + 1), at(j + 1, i));
    }
  if (centreFans) {
    const int bottom = int(a.vertices.size()), top = bottom + 1;
    a.vertices.push_back({0.0, 0.0, 0.0});
    a.vertices.push_back({0.0, 0.0, height});
    for (int i = 0; i < segments; ++i) {
      addTriangle(a, bottom, at(0, i + 1), at(0, i));
      addTriangle(a, top, at(rings, i), at(rings, i + 1));
    }
  } else {
    for (int i = 1; i + 1 < segments; ++i) {
      addTriangle(a, at(0, 0), at(0, i + 1), at(0, i));
      addTriangle(a, at(rings, 0), at(rings, i), at(rings, i + 1));
    }
  }
  for (int i = 0; i < segments; ++i) {
    shape.sharpEdges.push_back({at(0, i), at(0, i + 1)});
    shape.sharpEdges.push_back({at(rings, i), at(rings, i + 1)});
    if (bulge != 0.0) shape.sharpEdges.push_back({at(rings / 2, i), at(rings / 2, i + 1)});
  }
  return shape;
}
