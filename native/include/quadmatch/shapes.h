// Analytic test and demo meshes, generated in code (no downloads): flat square, L-shape,
// box shapes made of unit voxels (cube, frame with a hole), sphere, torus of revolution.
#pragma once
#include <string>
#include <vector>

#include "quadmatch/mesh.h"

namespace quadmatch {

struct Shape {
  MeshArrays arrays;
  std::vector<VertexPair> sharpEdges;  ///< edges along creases of the ideal shape
};

struct ShapeOptions {
  int resolution = 8;        ///< grid cells per unit length / per side
  bool quads = false;        ///< keep quads instead of triangulating
  double jitter = 0.0;       ///< interior vertices moved by up to jitter x spacing (deterministic)
  bool randomDiagonals = false;
  unsigned seed = 1;
};

/// Flat square [0,1]^2 in z = 0, with boundary.
Shape makeSquare(const ShapeOptions& options = {});
/// Flat L-shape: [0,2]x[0,1] union [0,1]x[0,2].
Shape makeLShape(const ShapeOptions& options = {});
/// Closed surface of a union of unit voxels (x, y, z integer cells); crease edges are listed as sharp.
Shape makeVoxelShape(const std::vector<std::array<int, 3>>& voxels, const ShapeOptions& options = {});
/// Unit cube [0,1]^3.
Shape makeCube(const ShapeOptions& options = {});
/// A 3x3x1 block with the centre voxel removed: genus 1 with sharp creases (the demo mesh).
Shape makeFrame(const ShapeOptions& options = {});
/// Unit sphere as a subdivided cube projected onto the sphere ("spherified cube").
Shape makeSphere(const ShapeOptions& options = {});
/// Torus of revolution with radii R (centre line) and r (tube); resolution cells around the tube.
Shape makeTorus(double R = 2.0, double r = 0.7, const ShapeOptions& options = {});
/// Shape by name: square, lshape, cube, frame, sphere, torus.
Shape makeShape(const std::string& name, const ShapeOptions& options = {});

}  // namespace quadmatch
