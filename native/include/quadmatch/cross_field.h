// Stage 1: a smooth per-face cross field (power-4 complex representation), aligned to principal
// curvature directions where they are reliable (the surface's own, or on a scan those of a smoothed
// copy, through that copy's field) and hard-aligned to feature edges, with the exact integer
// singularity index of every vertex.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "quadmatch/context.h"
#include "quadmatch/features.h"
#include "quadmatch/geometry.h"

namespace quadmatch {

enum class FieldGuidance { Auto, Surface, SmoothedCopy };

struct CrossFieldOptions {
  /// Weight of curvature alignment against smoothness (dimensionless; 0 = smoothest field).
  double curvatureAlignment = 0.01;
  /// Curvature anisotropy (|k1 - k2| times the bounding diagonal) below which directions count as unreliable.
  double reliableAnisotropy = 1.0;
  /// Connection weights 3|E|^2/(A_f + A_g) (better on irregular meshes) instead of 1.
  bool harmonicWeights = true;
  /// What the field aligns to: the surface's own curvature, or the field of a copy of the surface
  /// smoothed over smoothingScale (its stable curvature), or (Auto) the copy's where the surface's
  /// curvature directions disagree with it by more than stableCurvatureDegrees on average (a scan's
  /// noise), else the surface's own (CAD parts, clean meshes).
  FieldGuidance guidance = FieldGuidance::Auto;
  /// Distance the copy is smoothed over (mean curvature flow), as a fraction of the bounding
  /// diagonal: detail smaller than it neither turns the field nor makes singularities. 0 = no copy.
  double smoothingScale = 0.01;
  /// Weight of the alignment to the copy's field (as curvatureAlignment, which then acts on the copy).
  double smoothedAlignment = 0.3;
  double stableCurvatureDegrees = 8.0;
  /// Where the field follows the smoothed copy: an inner vertex's angle defect beyond this (a spike
  /// of a coarse or noisy mesh) is spread over the smoothing scale for the smoothness energy.
  double spikeDefectDegrees = 22.5;
  /// Opposite singularities closer than this (along the edges, a fraction of the bounding diagonal)
  /// are cancelled pairwise when the field solved again without them has fewer singularities. 0 = off.
  double dipoleRadius = 0.0;
};

struct Singularity {
  int vertex = -1;
  int index4 = 0;   ///< index x 4: +1 is a cube corner (valence 3), -1 valence 5
  int valence = 4;  ///< edges of the final quad layout at the vertex: 4 - index4 interior, 3 - index4 on the boundary
  bool boundary = false;
};

struct CrossField {
  std::vector<Complex> power;      ///< #F: unit z_f = u_f^4 in the face frame
  std::vector<Complex> direction;  ///< #F: principal 4th root u_f (one arm of the cross)
  std::vector<char> constrained;   ///< #F: fixed by a feature edge (or by a repaired corner's sector)
  std::vector<int> index4;         ///< #V: index x 4 (boundary vertices: 2 - quarter turns of their corner)
  std::vector<Singularity> singularities;
  int indexSum4 = 0;               ///< equals 4 x Euler characteristic (Poincare-Hopf)
  size_t stiffenedFans = 0;  ///< rounds (x10 each) of stiffer spokes round index >= +3/4 vertices in the field kept
  size_t guidanceDroppedFaces = 0;  ///< faces whose curvature guidance was dropped around an index >= +3/4 vertex (valence 1 or 0)
  bool followsSmoothedCopy = false;       ///< aligned to the smoothed copy's field (else the surface's curvature)
  double curvatureDisagreementDeg = -1;  ///< mean angle between the two guidances (-1: not compared)
  size_t smoothedCopySingularities = 0;  ///< singularities of the field on the smoothed copy
  size_t spreadSpikeVertices = 0;        ///< vertices whose defect beyond spikeDefectDegrees was spread
  size_t cancelledDipoles = 0;           ///< close pairs of opposite singularities cancelled (dipoleRadius)
  std::vector<Complex> powerBeforeCancelling;  ///< `power` before them (empty when none was cancelled)
  size_t smoothedCopyCancelledDipoles = 0;  ///< the same in the smoothed copy's field
  size_t collapsedFaces = 0;             ///< faces (nearly) collapsed in the smoothed copy: no guidance there
  double maxIndexResidual = 0.0;   ///< largest distance of an index argument from an integer (should be ~1e-12)
  size_t conflictingConstraintFaces = 0;  ///< faces with two feature edges that disagree (left free)
  size_t repairedBoundaryCorners = 0;  ///< boundary vertices (cusps, straight ears, sectors beside a sharp edge) the field turned into quad corners
  size_t repairedSharpCorners = 0;     ///< interior vertices where sharp edges meet with a sector the field left without a quarter turn
  StepSeconds stepSeconds;                ///< where the time went, in order
};

/// Computes the field. `given` (optional, #F unit power-4 values in the face frames) replaces the
/// solve: only the indices are computed. Throws InputError for a given field of the wrong size.
/// `orderings` (optional) keeps the factorizations' orderings for later solves of the same mesh.
CrossField computeCrossField(const TriMesh& mesh, const FaceFrames& frames, const Features& features,
                             const CrossFieldOptions& options, const Context& context,
                             const std::vector<Complex>* given = nullptr, OrderingCache* orderings = nullptr);

/// A given field as power-4 values per triangle: one 3D direction per input face (triangleToInputFace
/// maps triangles to them), projected into each triangle's plane. Throws InputError for a wrong
/// count or a direction (nearly) normal to its face.
std::vector<Complex> powerFieldFromDirections(const TriMesh& mesh, const FaceFrames& frames,
                                              const std::vector<int32_t>& triangleToInputFace, size_t inputFaces,
                                              const std::vector<std::array<double, 3>>& directions);

/// The steps of jagged boundary rims: pairs of opposite boundary corners (index +1/4 and -1/4) at
/// most two edges apart along a boundary loop. A scan's hole has them all along its rim, each pair
/// starting separatrices across the surface (thin strips of patches; the raw Stanford bunny's five
/// holes: 86 corners and 670 patches, 180 with the holes filled).
struct RimSteps {
  size_t jaggedLoops = 0;  ///< boundary loops with at least three such pairs
  size_t corners = 0;      ///< boundary singularities on those loops
  size_t stepPairs = 0;    ///< the pairs on them
};
RimSteps findRimSteps(const TriMesh& mesh, const std::vector<int>& index4);

/// Sets the indices (x 4, #V) and with them the singularities and their sum.
void setIndices(const TriMesh& mesh, std::vector<int> index4, CrossField& field);

/// The 4-field's turn (4 x the arms') crossing from face(h) to face(opp h), beyond the transport, in
/// (-pi, pi]. Measured on the edge's first halfedge and negated on the other, so that a half turn
/// (opposite power values: the arms 45 degrees apart, a tie) counts as +pi one way and -pi the other,
/// and the indices of the edge's two ends still sum as Poincare-Hopf says (a lone right triangle's
/// field, held along its three sides, had its ties counted +pi both ways: index sum 2 for a disc).
/// The indices sum these turns; the parameterization's jumps are read against them, so that both
/// break a tie the same way.
double fieldTurnAcross(const TriMesh& mesh, const FaceFrames& frames, const std::vector<Complex>& power,
                       OpenMesh::HalfedgeHandle h);

/// Index x 4 of every vertex for a power-4 field (used by the solve and by tests).
std::vector<int> computeIndices(const TriMesh& mesh, const FaceFrames& frames, const std::vector<Complex>& power,
                                double* maxResidual = nullptr);

/// The trivial connection of the singularities `prescribed` (index x 4 per vertex; Crane et al. 2010):
/// frames.transport turned by the smallest flow of curvature (uniform weights, diffused over the
/// whole surface) after which the holonomy round every inner vertex off the features (featureVertex)
/// is its prescribed quarter turns; the rest keep their defects. A smooth field under it winds round
/// those vertices only. The prescribed indices should sum to 4 x the Euler characteristic (else the
/// difference is spread over all vertices).
std::vector<Complex> trivialConnection(const TriMesh& mesh, const FaceFrames& frames, const std::vector<int>& prescribed,
                                       const std::vector<char>& featureVertex, double diagonal);

}  // namespace quadmatch
