// Stage 2: Poisson ("periodic") parameterization: a cut graph through the singularities, the field
// combed along a dual spanning tree, per-corner uv minimizing sum_f A_f |grad uv - F/h|^2 with a
// quarter-turn rotation and one free translation per cut arc, and feature edges constrained to be
// isolines. The result is exact: uv lives on a fixed-point grid and every transition is a quarter
// turn plus an integer translation that holds bit for bit.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "quadmatch/context.h"
#include "quadmatch/cross_field.h"

namespace quadmatch {

/// A point of the fixed-point grid: one parametric unit is 2^gridBits steps.
using GridUV = std::array<int64_t, 2>;

/// Chart change across a halfedge: x_g = R^rotation x_f + translation (R = quarter turn CCW).
struct Transition {
  int rotation = 0;  ///< 0..3
  GridUV translation{0, 0};

  GridUV apply(const GridUV& x) const;  // inline below: the tracing's innermost step
  Transition inverse() const;
  /// (this o other)(x) = this(other(x))
  Transition compose(const Transition& other) const;
  bool operator==(const Transition& o) const { return rotation == o.rotation && translation == o.translation; }
};
inline GridUV rotateQuarter(const GridUV& x, int turns) {
  switch (((turns % 4) + 4) % 4) {
    case 0: return x;
    case 1: return {-x[1], x[0]};
    case 2: return {-x[0], -x[1]};
    default: return {x[1], -x[0]};
  }
}
inline GridUV Transition::apply(const GridUV& x) const {
  const GridUV r = rotateQuarter(x, rotation);
  return {r[0] + translation[0], r[1] + translation[1]};
}

struct ParameterizationOptions {
  double sizing = 0.01;      ///< h as a fraction of the bounding diagonal: one parametric unit = h
  int stiffeningIterations = 5;  ///< budget of local MIQ-style stiffening re-solves (4 x this) while triangles near singularities are flipped
  /// A given parameterization to reproduce (given_parameterization.h): #F gradients of its u and v
  /// in its own charts. The solve then fits them instead of field / h (exact, up to a translation per
  /// chart, the grid and feature isolines) and keeps the result as it is (no stiffening); h = givenUnit.
  std::vector<std::array<Vec3, 2>> givenGradients;
  std::vector<int> givenRotation;  ///< #H: its quarter turns across each edge (they set the period jumps)
  double givenUnit = 0.0;
  /// (arc, coordinate): that coordinate of the arc's translation is held at 0 (axisAlignedPeriods).
  std::vector<std::array<int, 2>> zeroTranslations;
  /// A check for the tests: each local solve also assembles its region's faces anew, and the largest
  /// difference from the system it read from the kept energy goes to localSystemMismatch.
  bool checkLocalSystems = false;
  /// Flips left outside the singularities' 1-rings also get the positivity pass (a remedy: runLayout
  /// turns it on for a run whose layout is not valid; on the valid ones it changed Block at 45 degrees
  /// from valid to no conflict-free matching).
  bool unfoldAnywhere = false;
};

struct Parameterization {
  double h = 0.0;     ///< world units per parametric unit
  int gridBits = 0;   ///< grid steps per unit = 2^gridBits
  std::vector<GridUV> cornerUV;            ///< #H: uv of to_vertex(h) in chart(face(h)); unused on boundary halfedges
  std::vector<Transition> transition;      ///< #H: chart(face(h)) -> chart(face(opp h)); identity off the cut
  std::vector<char> isCutEdge;             ///< #E
  std::vector<Complex> combed;             ///< #F: combed cross-field representative (u axis)
  std::vector<int> isolineCoordinate;      ///< #E: for feature edges, the coordinate (0 = u, 1 = v) that is constant; else -1
  size_t cutEdges = 0, arcs = 0;
  std::vector<int> arcHalfedge;  ///< #arcs: a halfedge of each cut arc (its transition is the arc's)
  size_t alignedPeriods = 0;     ///< translations held at 0 by options.zeroTranslations
  size_t flippedTriangles = 0;
  size_t flippedNearSingularities = 0;  ///< flipped triangles within two rings of a singularity
  size_t flippedAtSingularities = 0;    ///< flipped triangles with a singularity as a corner (its 1-ring)
  /// Interior singularities whose 1-ring does not wrap round its cone (uv angle sum off by a full
  /// turn, e.g. 90 instead of 450 degrees), whether or not a triangle of it is flipped (with every
  /// triangle positive no flip count shows it): its ports are wrong.
  size_t windingDefects = 0;
  size_t windingRepairs = 0;  ///< rings the winding repair brought to their cone (fan with the exact cone)
  size_t nonExactConstraints = 0;          ///< constraint rows without a unit pivot (should be 0)
  int exactGridDenominator = 16;           ///< the free unknowns' grid: 16, or 1024 where 1/16 left rows inexact
  double maxTransitionError = 0.0;         ///< float check of the exact transitions (units)
  double isolineConstraintError = 0.0;     ///< largest deviation of a feature edge from its isoline (units)
  int stiffeningRounds = 0;
  size_t globalHessianEntries = 0;  ///< entries assembled for the global solve (lower triangle)
  size_t localHessianEntries = 0;   ///< Hessian entries the flip repairs' local solves read or brought up to date: their work
  size_t fanRegularizedSingularities = 0;  ///< singularities whose 1-ring was pulled into a fan (flips left)
  size_t positivityPasses = 0;  ///< positivity passes kept (1-rings the fans left flipped, re-solved with positive areas)
  bool localRoundsOutOfBudget = false;  ///< the flip repairs stopped at their work budget (the best map so far kept)
  size_t localSolves = 0;             ///< the flip repairs' local solves
  double localSystemMismatch = 0.0;   ///< with options.checkLocalSystems: largest entry difference / largest entry
  StepSeconds stepSeconds;  ///< where the time went, in order
  bool given = false;             ///< reproduces a given parameterization
  double givenDeviation = 0.0;    ///< largest uv edge difference from the given one (units; 0 up to the grid)

  double toUnits(int64_t q) const { return double(q) / double(int64_t(1) << gridBits); }
};

/// Computes the parameterization from the field. Throws SolverError if the system cannot be solved.
Parameterization computeParameterization(const TriMesh& mesh, const FaceFrames& frames, const Features& features,
                                         const CrossField& field, const ParameterizationOptions& options,
                                         const Context& context);

/// A closed component without singularities or feature edges (a torus) is laid out from one regular
/// vertex with 4 ports (ports.h), and its isolines come back into that vertex only when the periods
/// are axis-aligned; in a Poisson parameterization they are off by a little, and every isoline winds
/// on until the spiral stop (no layout). Per such component: the arc whose translation is most
/// u-aligned with its v held at 0, and the most v-aligned other one with its u held at 0 (rotation-
/// free arcs with independent translations only). Empty when there is nothing to align. Only arcs
/// whose translation is off its axis by less than `maxOffAxis` of its length count (a given map's
/// periods: float rounding, 1e-6).
std::vector<std::array<int, 2>> axisAlignedPeriods(const TriMesh& mesh, const CrossField& field, const Features& features,
                                                   const Parameterization& param, double maxOffAxis = 1.0);

/// Exact orientation (twice the signed area) of three grid points, as int128.
inline __int128 orient2d(const GridUV& a, const GridUV& b, const GridUV& c) {
  return __int128(b[0] - a[0]) * __int128(c[1] - a[1]) - __int128(b[1] - a[1]) * __int128(c[0] - a[0]);
}

}  // namespace quadmatch
