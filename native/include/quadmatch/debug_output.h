// Debug pictures as files (never a hand-off between stages).
#pragma once
#include <fstream>
#include <string>

#include "quadmatch/cross_field.h"
#include "quadmatch/output_polygons.h"
#include "quadmatch/parameterization.h"
#include "quadmatch/patch_layout.h"
#include "quadmatch/quad_mesh.h"
#include "quadmatch/separatrices.h"
#include "quadmatch/shapes.h"
#include "quadmatch/singularity_graph.h"

namespace quadmatch {

/// Closes a written file; throws InputError when not all of it was written (a full disk).
void closeWritten(std::ofstream& out, const std::string& path);

/// The cross field as OBJ line segments: two crossing segments per face centre, with singular
/// vertices written as points ("p"). Open in Blender, MeshLab, or any OBJ viewer.
void writeFieldObj(const TriMesh& mesh, const CrossField& field, const std::string& path);

/// The mesh with the per-corner parameterization as `vt` (in parametric units times `scale`):
/// with a checker texture in Blender it shows the isolines.
void writeParameterizationObj(const TriMesh& mesh, const Parameterization& param, const std::string& path,
                              double scale = 0.125);

/// Open separatrices as OBJ polylines ("l"), one object per port.
void writeSeparatricesObj(const SingularityGraph& graph, const std::string& path);

/// Layout curves (chosen separatrices) as OBJ polylines, one object per curve.
void writeCurvesObj(const SeparatrixGeometry& geometry, const std::string& path);

/// The split mesh with one group "g patch_K" per patch and its per-patch UVs as vt; its faces are
/// `polygons` (uncut input polygons whole, see output_polygons.h) when given, else the triangles.
void writeLayoutObj(const PatchLayout& layout, const std::string& path, const OutputPolygons* polygons = nullptr);

/// The quad mesh with one group "g patch_K" per layout patch and each quad's patch uv as vt.
void writeQuadMeshObj(const QuadMesh& quads, const std::string& path);

/// Polygon arrays as OBJ; the shape's sharp edges (if any) as two-index lines in `sharpPath`.
void writeShape(const Shape& shape, const std::string& objPath, const std::string& sharpPath);

}  // namespace quadmatch
