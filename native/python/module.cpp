// Python bindings (module quadmatch_native._native / the add-on's _native): thin wrappers over the
// core with explicit shape and dtype checks. Native work runs with the GIL released.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>

#include "quadmatch/errors.h"
#include "quadmatch/given_parameterization.h"
#include "quadmatch/intake.h"
#include "quadmatch/output_polygons.h"
#include "quadmatch/pipeline.h"
#include "quadmatch/quad_mesh.h"
#include "quadmatch/shapes.h"

namespace py = pybind11;
namespace qm = quadmatch;

namespace {

/// Set from any thread; the native stages poll it.
struct CancelToken {
  std::atomic<bool> flag{false};
};

py::array requireArray(const py::object& obj, const char* name, char kindWanted) {
  if (obj.is_none()) throw py::type_error(std::string(name) + " must be an array, got None");
  py::array arr = py::array::ensure(obj);
  if (!arr) throw py::type_error(std::string(name) + " must be array-like");
  const char kind = arr.dtype().kind();
  const bool ok = kindWanted == 'f' ? (kind == 'f') : (kind == 'i' || kind == 'u');
  if (!ok)
    throw py::type_error(std::string(name) + (kindWanted == 'f' ? " must be a float array (float32 or float64)"
                                                                 : " must be an integer array (int32 or int64)") +
                         ", got dtype " + std::string(py::str(arr.dtype())));
  return arr;
}

qm::MeshArrays arraysFromPython(const py::object& vertices, const py::object& faces) {
  qm::MeshArrays mesh;
  py::array v = requireArray(vertices, "vertices", 'f');
  if (v.ndim() != 2 || v.shape(1) != 3)
    throw py::value_error("vertices must have shape (N, 3), got " + std::string(py::str(py::tuple(
        py::cast(std::vector<py::ssize_t>(v.shape(), v.shape() + v.ndim()))))));
  auto vd = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(v);
  mesh.vertices.resize(size_t(vd.shape(0)));
  for (py::ssize_t i = 0; i < vd.shape(0); ++i)
    mesh.vertices[size_t(i)] = {vd.at(i, 0), vd.at(i, 1), vd.at(i, 2)};

  auto toInt32 = [](const py::array& a, const char* name) {
    auto ai = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
    std::vector<int32_t> out(size_t(ai.size()));
    const int64_t* p = ai.data();
    for (size_t k = 0; k < out.size(); ++k) {
      if (p[k] < INT32_MIN || p[k] > INT32_MAX)
        throw py::value_error(std::string(name) + " entry " + std::to_string(k) + " does not fit in int32");
      out[k] = int32_t(p[k]);
    }
    return out;
  };
  if (py::isinstance<py::tuple>(faces) && py::len(faces) == 2) {
    // Polygon layout as Blender stores it: (sizes per face, flat corner indices).
    py::tuple t = faces.cast<py::tuple>();
    py::array sizes = requireArray(t[0], "face sizes", 'i');
    py::array indices = requireArray(t[1], "face indices", 'i');
    if (sizes.ndim() != 1 || indices.ndim() != 1)
      throw py::value_error("face sizes and face indices must be 1-D arrays");
    mesh.faceSizes = toInt32(sizes, "face sizes");
    mesh.faceIndices = toInt32(indices, "face indices");
  } else {
    py::array f = requireArray(faces, "faces", 'i');
    if (f.ndim() != 2 || f.shape(1) < 3)
      throw py::value_error("faces must have shape (F, 3) or (F, 4), or be a tuple (face_sizes, face_indices)");
    mesh.faceIndices = toInt32(f, "faces");
    mesh.faceSizes.assign(size_t(f.shape(0)), int32_t(f.shape(1)));
  }
  return mesh;
}

std::vector<qm::VertexPair> pairsFromPython(const py::object& obj) {
  std::vector<qm::VertexPair> pairs;
  if (obj.is_none()) return pairs;
  py::array a = requireArray(obj, "sharp_edges", 'i');
  if (a.size() == 0) return pairs;
  if (a.ndim() != 2 || a.shape(1) != 2) throw py::value_error("sharp_edges must have shape (K, 2)");
  auto ai = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
  for (py::ssize_t i = 0; i < ai.shape(0); ++i) {
    // (A cast alone wrapped 2^32 + 1 to vertex 1: a wrong edge marked sharp without a word.)
    for (int c = 0; c < 2; ++c)
      if (ai.at(i, c) < INT32_MIN || ai.at(i, c) > INT32_MAX)
        throw py::value_error("sharp_edges entry (" + std::to_string(i) + ", " + std::to_string(c) + ") = " +
                              std::to_string(ai.at(i, c)) + " is no vertex index (it does not fit in int32)");
    pairs.push_back({int32_t(ai.at(i, 0)), int32_t(ai.at(i, 1))});
  }
  return pairs;
}

py::object jsonToPython(const nlohmann::json& json) {
  return py::module_::import("json").attr("loads")(json.dump());
}

qm::LayoutOptions optionsFromDict(const py::dict& d) {
  qm::LayoutOptions o;
  for (auto item : d) {
    const std::string key = py::str(item.first);
    py::handle value = item.second;
    auto number = [&]() {
      // (Python's True is an int: it would have passed as 1.)
      if ((!py::isinstance<py::int_>(value) && !py::isinstance<py::float_>(value)) || py::isinstance<py::bool_>(value))
        throw py::type_error("option '" + key + "' must be a number, got " + std::string(py::str(value.get_type().attr("__name__"))));
      return value.cast<double>();
    };
    if (key == "alpha") o.alpha = number();
    else if (key == "rho") o.rho = number();
    else if (key == "sizing") o.sizing = number();
    else if (key == "lmax_factor") o.lmaxFactor = number();
    else if (key == "time_limit") o.timeLimit = number();
    else if (key == "mip_gap") o.mipGap = number();
    else if (key == "max_irregular_fraction") o.maxIrregularFraction = number();
    else if (key == "sharp_angle") o.features.sharpAngleDeg = number();
    else if (key == "curvature_alignment") o.field.curvatureAlignment = number();
    else if (key == "field_smoothing") o.field.smoothingScale = number();
    else if (key == "smoothed_alignment") o.field.smoothedAlignment = number();
    else if (key == "dipole_radius") o.field.dipoleRadius = number();
    else if (key == "spike_defect") o.field.spikeDefectDegrees = number();
    else if (key == "field_guidance") o.field.guidance = qm::parseFieldGuidance(py::str(value));
    else if (key == "stop_after") o.stopAfter = qm::parseStage(py::str(value));
    else if (key == "lift_spiral_stop") {
      if (!py::isinstance<py::bool_>(value)) throw py::type_error("option 'lift_spiral_stop' must be a bool");
      o.liftSpiralStop = value.cast<bool>();
    }
    else if (key == "use_quad_structure") {
      if (!py::isinstance<py::bool_>(value)) throw py::type_error("option 'use_quad_structure' must be a bool");
      o.useQuadStructure = value.cast<bool>();
    }
    else if (key == "split_feature_edges") {
      if (!py::isinstance<py::bool_>(value)) throw py::type_error("option 'split_feature_edges' must be a bool");
      o.splitFeatureEdges = value.cast<bool>();
    }
    else
      throw py::value_error("unknown option '" + key +
                            "' (known: alpha, rho, sizing, lmax_factor, time_limit, mip_gap, sharp_angle, "
                            "curvature_alignment, field_smoothing, smoothed_alignment, dipole_radius, spike_defect, "
                            "field_guidance, stop_after, lift_spiral_stop, use_quad_structure, max_irregular_fraction, "
                            "split_feature_edges, "
                            "given_uv)");
  }
  return o;
}

py::dict shapeToPython(const qm::Shape& shape) {
  const auto& a = shape.arrays;
  py::array_t<double> vertices({py::ssize_t(a.vertices.size()), py::ssize_t(3)});
  auto vm = vertices.mutable_unchecked<2>();
  for (size_t i = 0; i < a.vertices.size(); ++i)
    for (int c = 0; c < 3; ++c) vm(py::ssize_t(i), c) = a.vertices[i][c];
  py::array_t<int32_t> sharp({py::ssize_t(shape.sharpEdges.size()), py::ssize_t(2)});
  auto sm = sharp.mutable_unchecked<2>();
  for (size_t i = 0; i < shape.sharpEdges.size(); ++i)
    for (int c = 0; c < 2; ++c) sm(py::ssize_t(i), c) = shape.sharpEdges[i][c];
  py::dict d;
  d["vertices"] = vertices;
  d["face_sizes"] = py::array_t<int32_t>(py::ssize_t(a.faceSizes.size()), a.faceSizes.data());
  d["face_indices"] = py::array_t<int32_t>(py::ssize_t(a.faceIndices.size()), a.faceIndices.data());
  d["sharp_edges"] = sharp;
  return d;
}

qm::Context makeContext(const py::object& progress, CancelToken* cancel) {
  qm::Context context;
  if (cancel) context.cancel = &cancel->flag;
  if (!progress.is_none()) {
    py::function fn = progress.cast<py::function>();
    context.progress = [fn](const std::string& stage, double fraction) {
      py::gil_scoped_acquire acquire;
      fn(stage, fraction);
    };
  }
  return context;
}

/// One pipeline run: the validated mesh and every stage's result, kept for re-solves.
struct Session {
  qm::MeshArrays input;  ///< the polygons as given (no vertices): for handing uncut ones back whole
  qm::SurfaceMesh surface;
  qm::LayoutOptions options;
  qm::LayoutResult result;

  void run(const py::object& vertices, const py::object& faces, const py::object& sharpEdges, const py::dict& opts,
           const py::object& progress, CancelToken* cancel) {
    qm::MeshArrays arrays = arraysFromPython(vertices, faces);
    std::vector<qm::VertexPair> pairs = pairsFromPython(sharpEdges);
    // A given parameterization: uv per face corner (N x 2, the faces' corner order), option "given_uv".
    py::dict scalarOptions = opts.attr("copy")();
    std::vector<qm::CornerUV> givenUV;
    if (scalarOptions.contains("given_uv")) {
      const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(scalarOptions["given_uv"]);
      if (!a || a.ndim() != 2 || a.shape(1) != 2)
        throw qm::InputError("option given_uv must be an N x 2 array of uv per face corner");
      auto m = a.unchecked<2>();
      givenUV.resize(size_t(a.shape(0)));
      for (py::ssize_t i = 0; i < a.shape(0); ++i) givenUV[size_t(i)] = {m(i, 0), m(i, 1)};
      PyDict_DelItemString(scalarOptions.ptr(), "given_uv");
    }
    options = optionsFromDict(scalarOptions);
    const qm::Context context = makeContext(progress, cancel);
    py::gil_scoped_release release;
    const qm::OneBlasThread oneBlasThread;  // as the CLI: the same rounding, and Blender keeps a core
    auto start = std::chrono::steady_clock::now();
    surface = qm::intakeMesh(arrays);
    std::vector<int> sharp = qm::sharpEdgesToMeshEdges(surface, pairs);
    if (!givenUV.empty()) options.givenUV = qm::cornerUVsOnHalfedges(surface, arrays, givenUV);
    input.faceSizes = std::move(arrays.faceSizes);
    input.faceIndices = std::move(arrays.faceIndices);
    qm::prepareSurface(surface, sharp, options);
    result = qm::LayoutResult{};
    result.timings.emplace_back("read", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    try {
      qm::runLayout(surface, sharp, options, context, result);
    } catch (const qm::NotImplementedError&) {
      // Reported in the stats ("not_implemented"), so that callers keep what was computed.
    }
  }

  void resolve(double alpha, const py::object& progress, CancelToken* cancel) {
    if (!result.graph) throw qm::InputError("this session has no graph to re-solve (it stopped before the graph)");
    options.alpha = alpha;
    const qm::Context context = makeContext(progress, cancel);
    py::gil_scoped_release release;
    const qm::OneBlasThread oneBlasThread;
    qm::solveLayout(surface, options, context, result);
  }

  /// The quad mesh of the kept layout (quad_mesh.h): vertices (N, 3), quads (Q, 4), patch (Q,), uv
  /// (Q, 4, 2) per quad corner, source_face (Q,): the input polygon under each quad's centre,
  /// source_vertices and source_weights (N, 3): the input triangle each vertex lies in and its
  /// barycentric weights there, and its stats.
  py::dict quadMesh(double quadSize) const {
    if (!result.patches) throw qm::InputError("no quad mesh: this session has no layout");
    qm::QuadMeshOptions options;
    options.quadSize = quadSize;
    qm::QuadMesh quads;
    {
      py::gil_scoped_release release;
      quads = qm::extractQuadMesh(*result.patches, options);
    }
    py::array_t<double> v({py::ssize_t(quads.points.size()), py::ssize_t(3)});
    auto vm = v.mutable_unchecked<2>();
    for (size_t i = 0; i < quads.points.size(); ++i)
      for (int c = 0; c < 3; ++c) vm(py::ssize_t(i), c) = quads.points[i][c];
    const py::ssize_t nq = py::ssize_t(quads.quads.size());
    py::array_t<int32_t> q({nq, py::ssize_t(4)}), patch(nq), sourceFace(nq);
    py::array_t<float> uv({nq, py::ssize_t(4), py::ssize_t(2)});
    auto qv = q.mutable_unchecked<2>();
    auto um = uv.mutable_unchecked<3>();
    for (py::ssize_t k = 0; k < nq; ++k) {
      patch.mutable_data()[k] = quads.patchOfQuad[size_t(k)];
      const int f = quads.faceOfQuad[size_t(k)];  // the input polygon under the quad's centre
      sourceFace.mutable_data()[k] = f < 0 ? -1 : surface.triangleToInputFace[result.patches->originalFace[size_t(f)]];
      for (int c = 0; c < 4; ++c) {
        qv(k, c) = quads.quads[size_t(k)][c];
        for (int d = 0; d < 2; ++d) um(k, c, d) = float(quads.uv[size_t(quads.quadUV[size_t(k)][c])][d]);
      }
    }
    // Per vertex: the input vertices of the triangle it lies in and its weights there, for carrying
    // the user's per-vertex data (vertex groups, shape keys) over.
    const py::ssize_t nv = py::ssize_t(quads.points.size());
    py::array_t<int32_t> sourceVertices({nv, py::ssize_t(3)});
    py::array_t<double> sourceWeights({nv, py::ssize_t(3)});
    auto svm = sourceVertices.mutable_unchecked<2>();
    auto swm = sourceWeights.mutable_unchecked<2>();
    for (py::ssize_t i = 0; i < nv; ++i) {
      const int f = quads.faceOfPoint[size_t(i)];
      const qm::SourcePoint at = f < 0 ? qm::SourcePoint{}
                                       : qm::sourcePointIn(surface.mesh, *result.patches, surface.intakeTriangle, f,
                                                           quads.points[size_t(i)]);
      for (int k = 0; k < 3; ++k) {
        svm(i, k) = f < 0 ? 0 : surface.vertexToInput[size_t(at.triangleVertices[k])];
        swm(i, k) = f < 0 ? (k == 0 ? 1.0 : 0.0) : at.weights[k];
      }
    }
    py::dict out;
    out["vertices"] = v;
    out["quads"] = q;
    out["source_vertices"] = sourceVertices;
    out["source_weights"] = sourceWeights;
    out["patch"] = patch;
    out["uv"] = uv;
    out["source_face"] = sourceFace;
    out["stats"] = jsonToPython(qm::quadMeshStats(quads, options));
    return out;
  }

  py::dict toPython() const {
    py::dict out = jsonToPython(qm::layoutStats(surface, result));
    if (result.separatrices && !result.separatrices->curves.empty()) {
      py::list list;
      for (const auto& curve : result.separatrices->curves) {
        py::array_t<double> a({py::ssize_t(curve.points.size()), py::ssize_t(3)});
        auto m = a.mutable_unchecked<2>();
        for (size_t i = 0; i < curve.points.size(); ++i)
          for (int c = 0; c < 3; ++c) m(py::ssize_t(i), c) = curve.points[i][c];
        list.append(a);
      }
      out["curves"] = list;  // layout curves on the surface, in the input's coordinates
    }
    if (result.patches && result.patches->mesh.n_faces() > 0) {
      const auto& pl = *result.patches;
      py::array_t<double> v({py::ssize_t(pl.mesh.n_vertices()), py::ssize_t(3)});
      auto vm = v.mutable_unchecked<2>();
      for (auto vh : pl.mesh.vertices())
        for (int c = 0; c < 3; ++c) vm(vh.idx(), c) = pl.mesh.point(vh)[c];
      const py::ssize_t nf = py::ssize_t(pl.mesh.n_faces());
      py::array_t<int32_t> t({nf, py::ssize_t(3)}), patch(nf);
      py::array_t<float> uv({nf, py::ssize_t(3), py::ssize_t(2)});
      auto tm = t.mutable_unchecked<2>();
      auto um = uv.mutable_unchecked<3>();
      auto pm = patch.mutable_unchecked<1>();
      const bool haveUV = pl.patchUV.size() == pl.mesh.n_halfedges();
      for (auto f : pl.mesh.faces()) {
        int k = 0;
        for (auto h : pl.mesh.fh_range(f)) {
          tm(f.idx(), k) = pl.mesh.to_vertex_handle(h).idx();
          for (int c = 0; c < 2; ++c) um(f.idx(), k, c) = haveUV ? float(pl.patchUV[h.idx()][c]) : 0.0f;
          ++k;
        }
        pm(f.idx()) = pl.patchOfFace[f.idx()];
      }
      std::vector<std::array<int32_t, 2>> seams;
      for (auto e : pl.mesh.edges())
        if (pl.isLayoutEdge[e.idx()]) seams.push_back({int32_t(e.v0().idx()), int32_t(e.v1().idx())});
      py::array_t<int32_t> seam({py::ssize_t(seams.size()), py::ssize_t(2)});
      if (!seams.empty()) std::memcpy(seam.mutable_data(), seams.data(), seams.size() * sizeof(seams[0]));
      // Provenance for carrying the user's attributes over: the input polygon, the input vertices of
      // the original triangle and each corner's barycentric weights in it.
      const qm::SourceCorners source = qm::computeSourceCorners(surface.mesh, pl, surface.intakeTriangle);
      py::array_t<int32_t> sourceFace(nf), sourceVertices({nf, py::ssize_t(3)});
      py::array_t<double> sourceWeights({nf, py::ssize_t(3), py::ssize_t(3)});
      auto sf = sourceFace.mutable_unchecked<1>();
      auto sv = sourceVertices.mutable_unchecked<2>();
      auto sw = sourceWeights.mutable_unchecked<3>();
      for (py::ssize_t f = 0; f < nf; ++f) {
        sf(f) = surface.triangleToInputFace[pl.originalFace[f]];
        for (int k = 0; k < 3; ++k) {
          sv(f, k) = surface.vertexToInput[source.triangleVertices[f][k]];
          for (int c = 0; c < 3; ++c) sw(f, k, c) = source.weights[f][k][c];
        }
      }
      // The polygons to build: uncut input polygons whole, the rest as the split's triangles.
      const qm::OutputPolygons polygons = qm::computeOutputPolygons(input, surface, pl, source);
      const auto toArray = [](const std::vector<int32_t>& values) {
        py::array_t<int32_t> a(py::ssize_t(values.size()));
        if (!values.empty()) std::memcpy(a.mutable_data(), values.data(), values.size() * sizeof(int32_t));
        return a;
      };
      py::array_t<int32_t> patchSize({py::ssize_t(pl.patches), py::ssize_t(2)});
      auto ps = patchSize.mutable_unchecked<2>();
      for (size_t p = 0; p < pl.patches; ++p)
        for (int k = 0; k < 2; ++k) ps(py::ssize_t(p), k) = p < pl.patchSize.size() ? pl.patchSize[p][k] : 0;
      // The patches that are not quad disks (an invalid layout's), for the user to find them.
      py::array_t<int32_t> flawed(py::ssize_t(pl.badPatches.size()));
      for (size_t k = 0; k < pl.badPatches.size(); ++k) flawed.mutable_data()[k] = pl.badPatches[k].patch;
      py::dict mesh;
      mesh["patch_size"] = patchSize;
      mesh["flawed_patches"] = flawed;
      mesh["uv_flipped_patches"] = toArray(pl.uvFlippedPatches);
      mesh["source_face"] = sourceFace;
      mesh["source_vertices"] = sourceVertices;
      mesh["source_weights"] = sourceWeights;
      mesh["vertices"] = v;
      mesh["triangles"] = t;
      mesh["uv"] = uv;
      mesh["patch"] = patch;
      mesh["seam_edges"] = seam;
      mesh["polygon_corners"] = toArray(polygons.corner);
      mesh["polygon_sizes"] = toArray(polygons.loopTotal);
      mesh["polygon_triangles"] = toArray(polygons.triangle);
      out["layout_mesh"] = mesh;
    }
    return out;
  }
};

}  // namespace

PYBIND11_MODULE(_native, m) {
  m.doc() = "QuadMatch native core: mesh intake and the quad-layout pipeline";
  m.attr("__version__") = "0.1.0";

  static py::exception<qm::InputError> inputError(m, "InputError", PyExc_ValueError);
  static py::exception<qm::CancelledError> cancelledError(m, "CancelledError", PyExc_Exception);
  static py::exception<qm::SolverError> solverError(m, "SolverError", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const qm::InputError& e) {
      PyErr_SetString(inputError.ptr(), e.what());
    } catch (const qm::CancelledError& e) {
      PyErr_SetString(cancelledError.ptr(), e.what());
    } catch (const qm::SolverError& e) {
      PyErr_SetString(solverError.ptr(), e.what());
    }
  });

  py::class_<CancelToken>(m, "CancelToken", "Cancel a running call from another thread")
      .def(py::init<>())
      .def("cancel", [](CancelToken& t) { t.flag = true; })
      .def_property_readonly("cancelled", [](const CancelToken& t) { return t.flag.load(); });

  m.def(
      "read_mesh",
      [](const std::string& path) {
        qm::MeshArrays a;
        {
          py::gil_scoped_release release;
          a = qm::readMeshFile(path);
        }
        qm::Shape s;
        s.arrays = std::move(a);
        py::dict d = shapeToPython(s);
        d.attr("pop")("sharp_edges");
        return d;
      },
      py::arg("path"), "Read OBJ/OFF/PLY/STL into raw arrays (vertices, face_sizes, face_indices).");

  m.def(
      "mesh_info",
      [](const py::object& vertices, const py::object& faces) {
        qm::MeshArrays arrays = arraysFromPython(vertices, faces);
        qm::MeshInfo info;
        {
          py::gil_scoped_release release;
          info = qm::intakeMesh(arrays).info;
        }
        return jsonToPython(qm::infoJson(info));
      },
      py::arg("vertices"), py::arg("faces"),
      "Validate a mesh and return its intake statistics. faces: (F,3)/(F,4) int array or (sizes, indices).");

  m.def(
      "run_layout",
      [](const py::object& vertices, const py::object& faces, const py::object& sharpEdges, const py::dict& options,
         const py::object& progress, CancelToken* cancel) {
        auto session = std::make_shared<Session>();
        session->run(vertices, faces, sharpEdges, options, progress, cancel);
        return session->toPython();
      },
      py::arg("vertices"), py::arg("faces"), py::arg("sharp_edges") = py::none(), py::arg("options") = py::dict(),
      py::arg("progress") = py::none(), py::arg("cancel") = nullptr,
      "Run the pipeline. Returns the stats dict plus 'curves' (list of (N,3) arrays, the chosen "
      "separatrices) and 'layout_mesh' (vertices, triangles, uv (F,3,2), patch (F,), seam_edges (K,2)) "
      "once they exist; 'failure' says why when no layout was found. Raises InputError (a ValueError) for "
      "bad input and CancelledError when the token is cancelled.");

  py::class_<Session, std::shared_ptr<Session>>(m, "LayoutSession",
                                                "A pipeline run that keeps its graph, for fast re-solves")
      .def(py::init([](const py::object& vertices, const py::object& faces, const py::object& sharpEdges,
                       const py::dict& options, const py::object& progress, CancelToken* cancel) {
             auto session = std::make_shared<Session>();
             session->run(vertices, faces, sharpEdges, options, progress, cancel);
             return session;
           }),
           py::arg("vertices"), py::arg("faces"), py::arg("sharp_edges") = py::none(),
           py::arg("options") = py::dict(), py::arg("progress") = py::none(), py::arg("cancel") = nullptr)
      .def("result", &Session::toPython, "The stats dict (with curves and layout_mesh) of the last solve")
      .def(
          "resolve",
          [](Session& session, double alpha, const py::object& progress, CancelToken* cancel) {
            session.resolve(alpha, progress, cancel);
            return session.toPython();
          },
          py::arg("alpha"), py::arg("progress") = py::none(), py::arg("cancel") = nullptr,
          "Matching and layout again with a new alpha, on the kept graph (no field/parameterization/graph).")
      .def("quad_mesh", &Session::quadMesh, py::arg("quad_size") = 1.0,
           "The quad mesh of the kept (valid) layout: each patch a grid of quads of about quad_size parametric "
           "units, conforming across patches; dict of vertices (N,3), quads (Q,4), patch (Q,), uv (Q,4,2), "
           "source_face (Q,) (the input polygon under each quad's centre), source_vertices and source_weights "
           "(N,3) (each vertex's input triangle and weights in it), stats. "
           "Raises InputError when the layout is not valid or the quad size gives too many quads.");

  m.def(
      "make_shape",
      [](const std::string& name, int resolution, bool quads) {
        qm::ShapeOptions options;
        options.resolution = resolution;
        options.quads = quads;
        return shapeToPython(qm::makeShape(name, options));
      },
      py::arg("name"), py::arg("resolution") = 8, py::arg("quads") = false,
      "Analytic meshes: square, lshape, cube, frame, sphere, torus.");
}
