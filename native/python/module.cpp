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
#include "quadmatch/intake.h"
#include "quadmatch/pipeline.h"
#include "quadmatch/shapes.h"

namespace py = pybind11;
namespace qm = quadmatch;

namespace {

using Vec3Array = std::vector<std::array<double, 3>>;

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
  for (py::ssize_t i = 0; i < ai.shape(0); ++i) pairs.push_back({int32_t(ai.at(i, 0)), int32_t(ai.at(i, 1))});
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
      if (!py::isinstance<py::int_>(value) && !py::isinstance<py::float_>(value))
        throw py::type_error("option '" + key + "' must be a number");
      return value.cast<double>();
    };
    if (key == "alpha") o.alpha = number();
    else if (key == "rho") o.rho = number();
    else if (key == "sizing") o.sizing = number();
    else if (key == "lmax_factor") o.lmaxFactor = number();
    else if (key == "time_limit") o.timeLimit = number();
    else if (key == "sharp_angle") o.features.sharpAngleDeg = number();
    else if (key == "curvature_alignment") o.field.curvatureAlignment = number();
    else if (key == "stop_after") o.stopAfter = qm::parseStage(py::str(value));
    else
      throw py::value_error("unknown option '" + key +
                            "' (known: alpha, rho, sizing, lmax_factor, time_limit, sharp_angle, "
                            "curvature_alignment, stop_after)");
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
        qm::MeshArrays arrays = arraysFromPython(vertices, faces);
        std::vector<qm::VertexPair> pairs = pairsFromPython(sharpEdges);
        qm::LayoutOptions layoutOptions = optionsFromDict(options);
        qm::Context context;
        if (cancel) context.cancel = &cancel->flag;
        std::function<void(const std::string&, double)> callback;
        if (!progress.is_none()) {
          py::function fn = progress.cast<py::function>();
          context.progress = [fn](const std::string& stage, double fraction) {
            py::gil_scoped_acquire acquire;
            fn(stage, fraction);
          };
        }
        nlohmann::json stats;
        std::vector<std::vector<Vec3Array>> curves(1);
        // The split mesh, copied out while the GIL is released.
        Vec3Array splitVertices;
        std::vector<std::array<int32_t, 3>> splitTriangles;
        std::vector<int32_t> splitPatch;
        std::vector<std::array<int32_t, 2>> seams;
        std::vector<std::array<float, 6>> splitUV;
        {
          py::gil_scoped_release release;
          auto start = std::chrono::steady_clock::now();
          qm::SurfaceMesh surface = qm::intakeMesh(arrays);
          std::vector<int> sharp = qm::sharpEdgesToMeshEdges(surface, pairs);
          qm::LayoutResult result;
          result.timings.emplace_back("read",
                                      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
          try {
            qm::runLayout(surface, sharp, layoutOptions, context, result);
          } catch (const qm::NotImplementedError&) {
            // Reported in the stats ("not_implemented"), so that callers keep what was computed.
          }
          stats = qm::layoutStats(surface, result);
          if (result.patches) {
            const auto& pl = *result.patches;
            for (auto v : pl.mesh.vertices()) {
              const auto p = pl.mesh.point(v);
              splitVertices.push_back({p[0], p[1], p[2]});
            }
            for (auto f : pl.mesh.faces()) {
              std::array<int32_t, 3> tri;
              std::array<float, 6> uv{};
              int k = 0;
              for (auto h : pl.mesh.fh_range(f)) {
                tri[k] = pl.mesh.to_vertex_handle(h).idx();
                if (pl.patchUV.size() == pl.mesh.n_halfedges()) {
                  uv[2 * k] = float(pl.patchUV[h.idx()][0]);
                  uv[2 * k + 1] = float(pl.patchUV[h.idx()][1]);
                }
                ++k;
              }
              splitTriangles.push_back(tri);
              splitUV.push_back(uv);
              splitPatch.push_back(pl.patchOfFace[f.idx()]);
            }
            for (auto e : pl.mesh.edges())
              if (pl.isLayoutEdge[e.idx()]) seams.push_back({int32_t(e.v0().idx()), int32_t(e.v1().idx())});
          }
          if (result.separatrices)
            for (const auto& curve : result.separatrices->curves) {
              Vec3Array points;
              for (const auto& p : curve.points) points.push_back({p[0], p[1], p[2]});
              curves[0].push_back(std::move(points));
            }
        }
        py::dict out = jsonToPython(stats);
        if (!curves[0].empty()) {
          py::list list;
          for (const auto& points : curves[0]) {
            py::array_t<double> a({py::ssize_t(points.size()), py::ssize_t(3)});
            auto m = a.mutable_unchecked<2>();
            for (size_t i = 0; i < points.size(); ++i)
              for (int c = 0; c < 3; ++c) m(py::ssize_t(i), c) = points[i][c];
            list.append(a);
          }
          out["curves"] = list;  // layout curves on the surface, in the input's coordinates
        }
        if (!splitTriangles.empty()) {
          py::dict mesh;
          py::array_t<double> v({py::ssize_t(splitVertices.size()), py::ssize_t(3)});
          std::memcpy(v.mutable_data(), splitVertices.data(), splitVertices.size() * sizeof(splitVertices[0]));
          py::array_t<int32_t> t({py::ssize_t(splitTriangles.size()), py::ssize_t(3)});
          std::memcpy(t.mutable_data(), splitTriangles.data(), splitTriangles.size() * sizeof(splitTriangles[0]));
          py::array_t<float> uv({py::ssize_t(splitUV.size()), py::ssize_t(3), py::ssize_t(2)});
          std::memcpy(uv.mutable_data(), splitUV.data(), splitUV.size() * sizeof(splitUV[0]));
          py::array_t<int32_t> seam({py::ssize_t(seams.size()), py::ssize_t(2)});
          if (!seams.empty()) std::memcpy(seam.mutable_data(), seams.data(), seams.size() * sizeof(seams[0]));
          mesh["vertices"] = v;
          mesh["triangles"] = t;
          mesh["uv"] = uv;
          mesh["patch"] = py::array_t<int32_t>(py::ssize_t(splitPatch.size()), splitPatch.data());
          mesh["seam_edges"] = seam;
          out["layout_mesh"] = mesh;
        }
        return out;
      },
      py::arg("vertices"), py::arg("faces"), py::arg("sharp_edges") = py::none(), py::arg("options") = py::dict(),
      py::arg("progress") = py::none(), py::arg("cancel") = nullptr,
      "Run the pipeline. Returns the stats dict (plus 'curves': a list of (N,3) arrays, the chosen "
      "separatrices, once they exist); when a stage is not implemented yet, the dict has "
      "'not_implemented' and 'completed_stage'. Raises InputError (a ValueError) for bad input and "
      "CancelledError when the token is cancelled.");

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
