// Mesh intake: reading files into raw arrays, validating them with specific messages,
// safe repairs (reported as warnings), triangulation, and the statistics `quadmatch info` prints.
#pragma once
#include <string>
#include <vector>

#include "quadmatch/mesh.h"

namespace quadmatch {

enum class FaceType { Triangle, Quad, Mixed };
const char* faceTypeName(FaceType type);

/// Intake statistics (the "input" block of the stats JSON).
struct MeshInfo {
  size_t vertices = 0;        ///< used vertices after repairs
  size_t inputVertices = 0;   ///< vertices as given
  size_t faces = 0;           ///< input polygons
  size_t triangles = 0;       ///< after triangulation
  size_t edges = 0;           ///< of the triangulated mesh
  FaceType faceType = FaceType::Triangle;
  size_t components = 0;
  size_t boundaryLoops = 0;
  size_t boundaryEdges = 0;
  long eulerCharacteristic = 0;  ///< V - E + F of the polygon mesh (equal to that of the triangulation)
  long genus = 0;                ///< sum over components of (2 - boundary loops - chi) / 2
  double bboxDiagonal = 0.0;
  size_t featureSplitEdges = 0;       ///< edges between feature vertices split before the field (refinement.h)
  size_t regionSplitEdges = 0;        ///< edges split in regions short of inner vertices (refinement.h)
  size_t regionSplitFaces = 0;        ///< triangles split at their centroids in such regions (refinement.h)
  std::vector<std::string> warnings;  ///< repairs that were done
  /// The tips of cracks of zero width (a vertex duplicated for one face, a seam split without being
  /// moved apart): the first named, with how many there are; empty when there is none. A warning:
  /// the layout takes a crack as a boundary, which usually works, and names it should it fail there.
  std::string zeroWidthCrack;
  /// Set when the mesh lies more than 1e9 times its size from the origin (how far, and what part of
  /// its size a double resolves there): also a warning.
  std::string farFromOrigin;
};

/// A validated, consistently oriented, edge- and vertex-manifold triangle mesh.
struct SurfaceMesh {
  TriMesh mesh;
  MeshInfo info;
  std::vector<int32_t> triangleToInputFace;  ///< #triangles: which input polygon each triangle came from
  std::vector<int32_t> vertexToInput;        ///< #V: input index of each kept vertex
  std::vector<int32_t> inputToVertex;        ///< #input vertices: kept index, or -1 when dropped
  std::vector<int32_t> componentOfFace;      ///< #triangles: connected component id
  /// After edges were split (refinement.h): per triangle, the vertices of the intake triangle it
  /// lies in. Empty: the triangles are the intake's own.
  std::vector<std::array<int32_t, 3>> intakeTriangle;
  /// When the input is pure quad: each quad's vertices (kept numbering), CCW, starting at the corner
  /// where its diagonal starts. Its two triangles are 2q and 2q+1 in `mesh`, split along corner 0 to 2.
  std::vector<std::array<int32_t, 4>> quads;
};

struct IntakeOptions {
  /// Faces whose area is below this fraction of the squared bounding-box diagonal count as zero-area.
  double zeroAreaRelative = 1e-14;
};

/// Reads OBJ, OFF, PLY or STL (by extension) with OpenMesh's readers into raw arrays, without
/// any connectivity processing, so that every defect can be named. Throws InputError.
MeshArrays readMeshFile(const std::string& path);

/// Validates and repairs the arrays and builds the triangle mesh. Throws InputError naming
/// the first offending element of the first problem found.
SurfaceMesh intakeMesh(const MeshArrays& arrays, const IntakeOptions& options = {});

/// Maps user-given sharp edges (input vertex pairs) to edges of the mesh. Throws InputError when a
/// pair is not an edge of the mesh.
std::vector<int> sharpEdgesToMeshEdges(const SurfaceMesh& surface, const std::vector<VertexPair>& pairs);

/// Reads a sharp-edge file: one edge per line as two 0-based input vertex indices ("#" comments).
std::vector<VertexPair> readSharpEdgeFile(const std::string& path);

/// Reads a cross-field file: one 3D direction (one arm of the cross) per input face, in the input's
/// face order, three numbers per line ("#" comments).
std::vector<std::array<double, 3>> readDirectionFile(const std::string& path);

}  // namespace quadmatch
