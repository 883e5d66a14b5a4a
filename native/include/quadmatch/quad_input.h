// Quad-mesh input (paper section 7): a pure quad mesh already is a field and a parameterization.
// Every quad becomes the unit square of its own chart, so the transitions across quad edges are exact
// quarter turns plus integer translations; the irregular vertices are the singularities. The graph,
// matching and layout stages then run unchanged on these charts (isolines from the ports run along
// edge loops). The base complex (all edge-loop separatrices from the irregular vertices) is reported
// to compare the layout against.
#pragma once
#include <vector>

#include "quadmatch/cross_field.h"
#include "quadmatch/features.h"
#include "quadmatch/intake.h"
#include "quadmatch/parameterization.h"

namespace quadmatch {

struct QuadStructure {
  std::vector<int> quadValence;          ///< #V: quads around the vertex
  std::vector<int> irregularVertices;    ///< interior with != 4 quads, boundary with != 2 quads
  std::vector<char> isDiagonal;          ///< #E of the triangulation: the diagonal inside a quad
  std::vector<char> isBaseComplexEdge;   ///< #E: on a separatrix of an irregular vertex or on the boundary
  std::vector<int> baseComplexPatchOfQuad;  ///< #quads
  size_t baseComplexPatches = 0;
  size_t baseComplexSeparatrices = 0;    ///< edge-loop walks from irregular vertices (each counted once)
};

/// True when the surface came from a pure quad mesh (its quads are recoverable).
inline bool isPureQuad(const SurfaceMesh& surface) { return !surface.quads.empty(); }

/// Irregular vertices and the base complex of a pure quad surface, by walking edge loops.
QuadStructure analyzeQuadStructure(const SurfaceMesh& surface);

/// Exact per-quad unit-square charts; one parametric unit is the mean quad edge length. Throws
/// InputError when a feature edge is a quad diagonal (it cannot be an isoline).
Parameterization quadParameterization(const SurfaceMesh& surface, const QuadStructure& quads,
                                      const FaceFrames& frames, const Features& features);

/// The cross field of a quad mesh: each triangle's cross along its chart's +u (the quad's edges);
/// indices counted from the quads (4 - quads interior, 2 - quads on the boundary).
CrossField quadCrossField(const SurfaceMesh& surface, const QuadStructure& quads, const Parameterization& charts,
                          const Features& features);

}  // namespace quadmatch
