#include "quadmatch/shapes.h"

#include <cmath>
#include <map>
#include <random>
#include <set>

#include "quadmatch/errors.h"

namespace quadmatch {
namespace {

using Lattice = std::array<int, 3>;

/// Collects grid quads over integer lattice points and turns them into arrays.
struct QuadBuilder {
  std::map<Lattice, int32_t> index;
  std::vector<Lattice> points;
  std::vector<std::array<int32_t, 4>> quads;

  int32_t vertex(const Lattice& p) {
    auto [it, inserted] = index.emplace(p, int32_t(points.size()));
    if (inserted) points.push_back(p);
    return it->second;
  }
  void quad(const Lattice& a, const Lattice& b, const Lattice& c, const Lattice& d) {
    quads.push_back({vertex(a), vertex(b), vertex(c), vertex(d)});
  }

  Shape finish(const ShapeOptions& options, double scale) const {
    Shape shape;
    auto& arrays = shape.arrays;
    for (const auto& p : points) arrays.vertices.push_back({p[0] * scale, p[1] * scale, p[2] * scale});
    std::mt19937 rng(options.seed);
    std::bernoulli_distribution coin(0.5);
    for (const auto& q : quads) {
      if (options.quads) {
        arrays.faceSizes.push_back(4);
        arrays.faceIndices.insert(arrays.faceIndices.end(), q.begin(), q.end());
      } else {
        bool flip = options.randomDiagonals && coin(rng);
        int s = flip ? 1 : 0;
        for (int t = 0; t < 2; ++t) {  // (s, s+1, s+2) and (s, s+2, s+3)
          arrays.faceSizes.push_back(3);
          arrays.faceIndices.push_back(q[s]);
          arrays.faceIndices.push_back(q[(s + 1 + t) % 4]);
          arrays.faceIndices.push_back(q[(s + 2 + t) % 4]);
        }
      }
    }
    return shape;
  }
};

void jitterInterior(Shape& shape, const ShapeOptions& options, double spacing) {
  if (options.jitter <= 0) return;
  // Boundary vertices are those on an edge used once.
  std::map<std::pair<int, int>, int> uses;
  size_t k = 0;
  for (int32_t n : shape.arrays.faceSizes) {
    for (int32_t i = 0; i < n; ++i) {
      int a = shape.arrays.faceIndices[k + i], b = shape.arrays.faceIndices[k + (i + 1) % n];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
    k += size_t(n);
  }
  std::vector<char> onBoundary(shape.arrays.vertices.size(), 0);
  for (const auto& [e, count] : uses)
    if (count == 1) onBoundary[e.first] = onBoundary[e.second] = 1;
  std::mt19937 rng(options.seed * 7919u + 17u);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (size_t v = 0; v < shape.arrays.vertices.size(); ++v)
    if (!onBoundary[v]) {
      shape.arrays.vertices[v][0] += options.jitter * spacing * u(rng);
      shape.arrays.vertices[v][1] += options.jitter * spacing * u(rng);
    }
}

Shape planarCells(const std::vector<std::array<int, 2>>& cells, const ShapeOptions& options) {
  const int n = std::max(1, options.resolution);
  QuadBuilder builder;
  for (auto [cx, cy] : cells)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        int x = cx * n + i, y = cy * n + j;
        builder.quad({x, y, 0}, {x + 1, y, 0}, {x + 1, y + 1, 0}, {x, y + 1, 0});
      }
  Shape shape = builder.finish(options, 1.0 / n);
  jitterInterior(shape, options, 1.0 / n);
  return shape;
}

}  // namespace

Shape makeSquare(const ShapeOptions& options) { return planarCells({{0, 0}}, options); }

Shape makeLShape(const ShapeOptions& options) { return planarCells({{0, 0}, {1, 0}, {0, 1}}, options); }

Shape makeVoxelShape(const std::vector<std::array<int, 3>>& voxels, const ShapeOptions& options) {
  const int n = std::max(1, options.resolution);
  std::set<Lattice> solid(voxels.begin(), voxels.end());
  QuadBuilder builder;
  // Per lattice edge, the normals (axis*2+side) of the grid quads around it, to find the creases.
  std::map<std::pair<int32_t, int32_t>, std::set<int>> edgeNormals;
  for (const auto& voxel : solid)
    for (int axis = 0; axis < 3; ++axis)
      for (int side = 0; side < 2; ++side) {
        Lattice neighbour = voxel;
        neighbour[axis] += side ? 1 : -1;
        if (solid.count(neighbour)) continue;
        // u x v = +e_axis; swap for the negative side so that quads face outwards.
        int u = (axis + 1) % 3, v = (axis + 2) % 3;
        if (!side) std::swap(u, v);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < n; ++j) {
            Lattice base{voxel[0] * n, voxel[1] * n, voxel[2] * n};
            base[axis] += side ? n : 0;
            Lattice p[4];
            for (int c = 0; c < 4; ++c) {
              p[c] = base;
              p[c][u] += i + (c == 1 || c == 2);
              p[c][v] += j + (c >= 2);
            }
            builder.quad(p[0], p[1], p[2], p[3]);
            const auto& q = builder.quads.back();
            for (int c = 0; c < 4; ++c) {
              int32_t a = q[c], b = q[(c + 1) % 4];
              edgeNormals[{std::min(a, b), std::max(a, b)}].insert(axis * 2 + side);
            }
          }
      }
  Shape shape = builder.finish(options, 1.0 / n);
  for (const auto& [edge, normals] : edgeNormals)
    if (normals.size() > 1) shape.sharpEdges.push_back({edge.first, edge.second});
  return shape;
}

Shape makeCube(const ShapeOptions& options) { return makeVoxelShape({{0, 0, 0}}, options); }

Shape makeFrame(const ShapeOptions& options) {
  std::vector<std::array<int, 3>> voxels;
  for (int x = 0; x < 3; ++x)
    for (int y = 0; y < 3; ++y)
      if (x != 1 || y != 1) voxels.push_back({x, y, 0});
  return makeVoxelShape(voxels, options);
}

Shape makeSphere(const ShapeOptions& options) {
  Shape shape = makeCube(options);
  shape.sharpEdges.clear();
  // Warp each cube coordinate by tan to even out the cells, then project onto the unit sphere.
  for (auto& p : shape.arrays.vertices) {
    double q[3];
    for (int c = 0; c < 3; ++c) q[c] = std::tan((2.0 * p[c] - 1.0) * M_PI / 4.0);
    double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    for (int c = 0; c < 3; ++c) p[c] = q[c] / len;
  }
  return shape;
}

Shape makeTorus(double R, double r, const ShapeOptions& options) {
  if (!(R > r && r > 0)) throw InputError("torus radii must satisfy R > r > 0");
  const int nv = std::max(3, options.resolution);
  const int nu = std::max(3, int(std::lround(nv * R / r)));
  QuadBuilder builder;
  // Lattice (i, j, 0) with periodic wrap: i mod nu around the centre line, j mod nv around the tube.
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      int i1 = (i + 1) % nu, j1 = (j + 1) % nv;
      builder.quad({i, j, 0}, {i1, j, 0}, {i1, j1, 0}, {i, j1, 0});
    }
  Shape shape = builder.finish(options, 1.0);
  for (size_t k = 0; k < builder.points.size(); ++k) {
    double u = 2 * M_PI * builder.points[k][0] / nu, v = 2 * M_PI * builder.points[k][1] / nv;
    // Orientation: with this parameter order the normals point outwards.
    shape.arrays.vertices[k] = {(R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u),
                                r * std::sin(v)};
  }
  return shape;
}

Shape makeShape(const std::string& name, const ShapeOptions& options) {
  if (name == "square") return makeSquare(options);
  if (name == "lshape") return makeLShape(options);
  if (name == "cube") return makeCube(options);
  if (name == "frame") return makeFrame(options);
  if (name == "sphere") return makeSphere(options);
  if (name == "torus") return makeTorus(2.0, 0.7, options);
  throw InputError("unknown shape '" + name + "': use square, lshape, cube, frame, sphere or torus");
}

}  // namespace quadmatch
