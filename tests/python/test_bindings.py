"""Binding tests for the native module (run by CTest with PYTHONPATH=build/python)."""

import ctypes
import json
import os
import subprocess
import sys
import textwrap
import threading
import time
import unittest
from pathlib import Path

import numpy as np

import _native as qm


def cube(resolution=3):
    shape = qm.make_shape("cube", resolution=resolution)
    return shape["vertices"], (shape["face_sizes"], shape["face_indices"]), shape["sharp_edges"]


class ShapesAndDtypes(unittest.TestCase):
    def test_triangle_array_and_polygon_tuple_agree(self):
        v, (sizes, idx), _ = cube()
        tris = idx.reshape(-1, 3)
        a = qm.mesh_info(v, tris)
        b = qm.mesh_info(v.astype(np.float32), (sizes, idx.astype(np.int64)))
        self.assertEqual(a["triangles"], b["triangles"])
        self.assertEqual(a["euler_characteristic"], 2)

    def test_bad_dtypes_are_type_errors(self):
        v, (sizes, idx), _ = cube()
        with self.assertRaises(TypeError):
            qm.mesh_info(v.astype(np.int32), idx.reshape(-1, 3))
        with self.assertRaises(TypeError):
            qm.mesh_info(v, idx.reshape(-1, 3).astype(np.float64))
        with self.assertRaises(TypeError):
            qm.mesh_info(None, idx.reshape(-1, 3))
        with self.assertRaises(TypeError):
            qm.run_layout(v, idx.reshape(-1, 3), options={"alpha": "five"})
        with self.assertRaisesRegex(TypeError, "option 'time_limit' must be a number, got bool"):
            qm.run_layout(v, idx.reshape(-1, 3), options={"time_limit": True})

    def test_bad_shapes_are_value_errors(self):
        v, (sizes, idx), _ = cube()
        with self.assertRaises(ValueError):
            qm.mesh_info(v[:, :2], idx.reshape(-1, 3))
        with self.assertRaises(ValueError):
            qm.mesh_info(v, idx.reshape(-1, 2))
        with self.assertRaises(ValueError):
            qm.mesh_info(v, (sizes.reshape(-1, 1), idx))
        with self.assertRaises(ValueError):
            qm.run_layout(v, idx.reshape(-1, 3), sharp_edges=np.zeros((3, 3), dtype=np.int32))
        with self.assertRaisesRegex(ValueError, "sharp_edges entry \\(0, 1\\) = 4294967297 is no vertex index"):
            qm.run_layout(v, idx.reshape(-1, 3), sharp_edges=np.array([[0, 2**32 + 1]], dtype=np.int64))
        with self.assertRaises(ValueError):
            qm.run_layout(v, idx.reshape(-1, 3), options={"no_such_option": 1})

    def test_input_errors_are_value_errors_with_the_message(self):
        v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], dtype=np.float64)
        f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]], dtype=np.int32)
        with self.assertRaises(qm.InputError) as ctx:
            qm.mesh_info(v, f)
        self.assertIsInstance(ctx.exception, ValueError)
        self.assertIn("non-manifold edge between vertices 0 and 1", str(ctx.exception))
        with self.assertRaises(qm.InputError):
            qm.run_layout(v, f, options={"alpha": -1.0})

    def test_non_contiguous_input_is_accepted(self):
        v, (sizes, idx), _ = cube()
        wide = np.zeros((len(v), 6))
        wide[:, ::2] = v
        info = qm.mesh_info(wide[:, ::2], idx.reshape(-1, 3))
        self.assertEqual(info["vertices"], len(v))


class Pipeline(unittest.TestCase):
    def test_cube_field_and_not_implemented_report(self):
        v, faces, sharp = cube(4)
        calls = []
        stats = qm.run_layout(v, faces, sharp, {}, progress=lambda stage, f: calls.append((stage, f)))
        self.assertEqual(stats["field"]["count"], 8)
        self.assertEqual(stats["field"]["index_sum4"], 8)
        self.assertEqual(stats["completed_stage"], "layout")
        self.assertNotIn("not_implemented", stats)
        self.assertEqual(stats["layout"]["uv_flipped"], 0)
        self.assertEqual(stats["layout"]["patches"], 6)
        self.assertTrue(stats["layout"]["valid"])
        self.assertEqual(len(stats["curves"]), 12)
        self.assertEqual(stats["layout"]["rejected_separatrices"], 0)
        self.assertEqual(stats["graph"]["fixed_edges"], 12)
        self.assertEqual(stats["matching"]["status"], "optimal")
        self.assertEqual(stats["matching"]["chosen_edges"], 12)
        self.assertEqual(stats["parameterization"]["max_transition_error"], 0.0)
        self.assertEqual(stats["parameterization"]["ports"], 24)
        self.assertTrue(any(stage == "field" for stage, _ in calls))
        for key in ("input", "field", "timings_s", "peak_memory_mb"):
            self.assertIn(key, stats)

    def test_field_guidance_option(self):
        # A noisy sphere (vertices moved along the normal): Automatic follows the smoothed copy, and
        # "surface" forces the surface's own curvature; a wrong value names the valid ones.
        shape = qm.make_shape("sphere", resolution=12)
        v = np.array(shape["vertices"], dtype=np.float64)
        rng = np.random.default_rng(3)
        v *= (1.0 + 0.05 * rng.uniform(-1, 1, len(v)))[:, None]
        faces = (shape["face_sizes"], shape["face_indices"])
        auto = qm.run_layout(v, faces, None, {"stop_after": "field"})
        own = qm.run_layout(v, faces, None, {"stop_after": "field", "field_guidance": "surface"})
        self.assertEqual(auto["field"]["guidance"], "smoothed copy")
        self.assertGreater(auto["field"]["curvature_disagreement_deg"], 8.0)
        self.assertEqual(own["field"]["guidance"], "surface")
        self.assertLess(auto["field"]["count"], own["field"]["count"])
        with self.assertRaisesRegex(ValueError, "auto, surface or smoothed"):
            qm.run_layout(v, faces, None, {"field_guidance": "noisy"})
        with self.assertRaisesRegex(ValueError, "field-smoothing"):
            qm.run_layout(v, faces, None, {"field_smoothing": -0.5})
        with self.assertRaisesRegex(ValueError, "smoothed-alignment"):
            qm.run_layout(v, faces, None, {"smoothed_alignment": -1})
        # The copy's field as the target, 100 times as strongly: still a field with Poincare-Hopf.
        strong = qm.run_layout(v, faces, None, {"stop_after": "field", "smoothed_alignment": 30.0})
        self.assertEqual(strong["field"]["guidance"], "smoothed copy")
        self.assertEqual(strong["field"]["index_sum4"], auto["field"]["index_sum4"])
        self.assertIn("spread_spike_vertices", strong["field"])
        # Close singularity pairs cancelled: never more singularities, the same index sum.
        paired = qm.run_layout(v, faces, None, {"stop_after": "field", "dipole_radius": 0.1})
        self.assertEqual(paired["field"]["index_sum4"], auto["field"]["index_sum4"])
        self.assertLessEqual(paired["field"]["count"], auto["field"]["count"])
        self.assertEqual(auto["field"]["cancelled_dipoles"], 0)
        with self.assertRaisesRegex(ValueError, "dipole-radius"):
            qm.run_layout(v, faces, None, {"dipole_radius": -1})
        # A lower spike defect spreads the excess of more vertices: the same index sum.
        spread = qm.run_layout(v, faces, None, {"stop_after": "field", "spike_defect": 2.0})
        self.assertGreater(spread["field"]["spread_spike_vertices"], auto["field"]["spread_spike_vertices"])
        self.assertEqual(spread["field"]["index_sum4"], auto["field"]["index_sum4"])
        with self.assertRaisesRegex(ValueError, "spike-defect"):
            qm.run_layout(v, faces, None, {"spike_defect": 0})

    def test_lift_spiral_stop_option(self):
        # The cube's graph has a perfect matching: nothing to lift, with the option on or off; the
        # stats say so. The option takes a bool only.
        v, faces, sharp = cube()
        for lift in (True, False):
            stats = qm.run_layout(v, faces, sharp, {"lift_spiral_stop": lift})
            self.assertTrue(stats["layout"]["valid"])
            self.assertFalse(stats["graph"]["spiral_stop_lifted"])
            self.assertEqual(stats["graph"]["spiral_stop_matching"], "")
            self.assertNotIn("lifted_spiral_stop", stats["timings_s"])
        with self.assertRaisesRegex(TypeError, "lift_spiral_stop"):
            qm.run_layout(v, faces, sharp, {"lift_spiral_stop": 1})

    def test_stop_after_read(self):
        v, faces, sharp = cube()
        stats = qm.run_layout(v, faces, sharp, {"stop_after": "read"})
        self.assertNotIn("field", stats)
        self.assertNotIn("not_implemented", stats)

    def test_given_uv_is_used_and_validated(self):
        shape = qm.make_shape("square", resolution=6)
        v, sizes, idx = shape["vertices"], shape["face_sizes"], shape["face_indices"]
        uv = v[idx][:, :2] * 7.0  # per face corner: the plane's own coordinates, a periodic map
        stats = qm.run_layout(v, (sizes, idx), None, {"given_uv": uv, "stop_after": "parameterization"})
        self.assertTrue(stats["parameterization"]["given"])
        self.assertLess(stats["parameterization"]["given_deviation"], 1e-6)
        self.assertAlmostEqual(stats["parameterization"]["h"], 1 / 7.0, places=9)
        broken = uv.copy()
        broken[0] += (0.3, 0.1)  # one corner moved alone: its edges no longer agree with the neighbours'
        with self.assertRaisesRegex(ValueError, "not a periodic parameterization"):
            qm.run_layout(v, (sizes, idx), None, {"given_uv": broken})
        with self.assertRaisesRegex(ValueError, "given_uv must be an N x 2 array"):
            qm.run_layout(v, (sizes, idx), None, {"given_uv": uv[:, :1]})
        with self.assertRaisesRegex(ValueError, "one uv per face corner"):
            qm.run_layout(v, (sizes, idx), None, {"given_uv": uv[:-1]})

    def test_split_feature_edges_option_and_provenance(self):
        # A cylinder whose end discs are fanned from a rim vertex (no vertex inside), rims sharp.
        segments, rings = 16, 4
        ring = np.arange(segments)
        phi = 2 * np.pi * ring / segments
        v = np.array([(np.cos(a), np.sin(a), j / rings) for j in range(rings + 1) for a in phi])
        at = lambda j, i: j * segments + i % segments  # noqa: E731
        tris = [t for j in range(rings) for i in range(segments)
                for t in ((at(j, i), at(j, i + 1), at(j + 1, i + 1)), (at(j, i), at(j + 1, i + 1), at(j + 1, i)))]
        tris += [(at(0, 0), at(0, i + 1), at(0, i)) for i in range(1, segments - 1)]
        tris += [(at(rings, 0), at(rings, i), at(rings, i + 1)) for i in range(1, segments - 1)]
        tris = np.array(tris, dtype=np.int32)
        sharp = np.array([(at(j, i), at(j, i + 1)) for j in (0, rings) for i in range(segments)], dtype=np.int32)
        split = qm.run_layout(v, tris, sharp, {})
        self.assertEqual(split["input"]["feature_split_edges"], 2 * (segments - 3))
        self.assertTrue(split["layout"]["valid"])
        self.assertEqual(split["layout"]["patches"], 14)  # caps: a disc in a ring of 4; the rims bound patches
        self.assertEqual(split["layout"]["feature_loops"], 2)
        whole = qm.run_layout(v, tris, sharp, {"split_feature_edges": False, "stop_after": "parameterization"})
        self.assertEqual(whole["input"]["feature_split_edges"], 0)
        self.assertGreater(whole["parameterization"]["flipped_triangles"], 0)
        with self.assertRaisesRegex(TypeError, "split_feature_edges"):
            qm.run_layout(v, tris, sharp, {"split_feature_edges": 1})
        # Provenance names input triangles and input vertices only; the weights give back every
        # layout vertex (the split's midpoints and the curves' points alike).
        mesh = split["layout_mesh"]
        face, corners, weights = mesh["source_face"], mesh["source_vertices"], mesh["source_weights"]
        self.assertTrue(np.all((face >= 0) & (face < len(tris))))
        np.testing.assert_array_equal(np.sort(corners, axis=1), np.sort(tris[face], axis=1))
        np.testing.assert_allclose(weights.sum(axis=2), 1.0, atol=1e-12)
        rebuilt = np.einsum("fkc,fcx->fkx", weights, v[corners])
        np.testing.assert_allclose(rebuilt, mesh["vertices"][mesh["triangles"]], atol=1e-9)
        # Triangle input: the polygons to build are the split's triangles, in order.
        np.testing.assert_array_equal(mesh["polygon_sizes"], np.full(len(mesh["triangles"]), 3))
        np.testing.assert_array_equal(mesh["polygon_corners"], np.arange(3 * len(mesh["triangles"])))
        np.testing.assert_array_equal(mesh["polygon_triangles"], np.arange(len(mesh["triangles"])))

    def test_cancel_before_start(self):
        v, faces, sharp = cube()
        token = qm.CancelToken()
        token.cancel()
        self.assertTrue(token.cancelled)
        with self.assertRaises(qm.CancelledError):
            qm.run_layout(v, faces, sharp, {}, cancel=token)

    def test_gil_is_released_during_native_work(self):
        shape = qm.make_shape("sphere", resolution=110)  # ~145k triangles
        ticks = []
        running = threading.Event()
        running.set()

        def count():
            while running.is_set():
                ticks.append(time.perf_counter())
                time.sleep(0.001)

        thread = threading.Thread(target=count)
        thread.start()
        time.sleep(0.01)
        start = time.perf_counter()
        qm.run_layout(shape["vertices"], (shape["face_sizes"], shape["face_indices"]), None, {"stop_after": "field"})
        end = time.perf_counter()
        running.clear()
        thread.join()
        during = [t for t in ticks if start < t < end]
        self.assertGreater(end - start, 0.05, "the call was too short to test anything")
        # With the GIL held the counter would not tick at all during the call.
        self.assertGreater(len(during), 0.25 * (end - start) / 0.0011)

    def test_flips_are_unfolded_only_where_the_matching_succeeded(self):
        # The unfolding remedy runs again with the flips unfolded where the patches came out wrong on
        # a conflict-free perfect matching. Where the matching itself failed, the flips did not make
        # the patches: the poked cube with a material jumble (conflicts relaxed, ports left open, 186
        # flipped triangles) ran two unfolded runs for nothing (Chassis at 30 degrees: four, 16 of 38 s).
        data = Path(__file__).resolve().parents[1] / "data"

        def stages_of(name, options, sharp=None):
            mesh = qm.read_mesh(str(data / name))
            stages = set()
            stats = qm.run_layout(mesh["vertices"], (mesh["face_sizes"], mesh["face_indices"]), sharp, options,
                                  progress=lambda stage, f: stages.add(stage))
            return stats, [s for s in stages if "flips unfolded" in s]

        sharp = np.loadtxt(data / "poked_cube_material_jumble.sharp", dtype=np.int64).reshape(-1, 2)
        stats, unfolded = stages_of("poked_cube_material_jumble.obj", {}, sharp)
        self.assertFalse(stats["layout"]["valid"])
        self.assertTrue(stats["matching"]["conflicts_relaxed"])
        self.assertGreater(stats["parameterization"]["flipped_triangles"], 0)
        self.assertEqual(unfolded, [])
        # The cube with three holes at 30 degrees: one patch not a quad disk on a conflict-free matching, 1
        # flipped triangle: unfolded (the other guidance's layout is kept, valid).
        stats, unfolded = stages_of("cube_three_holes_ties.obj", {"sharp_angle": 30})
        self.assertTrue(stats["layout"]["valid"])
        self.assertNotEqual(unfolded, [])


if __name__ == "__main__":
    unittest.main()


class Session(unittest.TestCase):
    def test_resolve_with_new_alpha_matches_a_fresh_run(self):
        shape = qm.make_shape("frame", resolution=3)
        args = (shape["vertices"], (shape["face_sizes"], shape["face_indices"]), shape["sharp_edges"])
        session = qm.LayoutSession(*args, {"alpha": 5.0})
        first = session.result()
        self.assertTrue(first["layout"]["valid"])
        start = time.perf_counter()
        again = session.resolve(0.5)
        resolve_seconds = time.perf_counter() - start
        fresh = qm.run_layout(*args, {"alpha": 0.5})
        self.assertAlmostEqual(again["matching"]["objective"], fresh["matching"]["objective"], places=6)
        self.assertEqual(again["layout"]["patches"], fresh["layout"]["patches"])
        self.assertEqual(again["graph"]["edges"], first["graph"]["edges"])
        self.assertLess(resolve_seconds, 1.0)
        # Field and graph timings stay those of the first run; matching/layout are new.
        self.assertEqual(again["timings_s"]["field"], first["timings_s"]["field"])
        self.assertFalse(again["matching"]["reused_earlier_solve"])
        # Back to an alpha already solved: the kept solve, the same layout.
        back = session.resolve(5.0)
        self.assertTrue(back["matching"]["reused_earlier_solve"])
        self.assertEqual(back["matching"]["objective"], first["matching"]["objective"])
        self.assertEqual(back["layout"]["patches"], first["layout"]["patches"])
        self.assertEqual(list(back["layout_mesh"]["patch"]), list(first["layout_mesh"]["patch"]))

    def test_quad_mesh_of_the_kept_layout(self):
        # The frame (genus 1, creases sharp): a closed quad mesh of its topology, every quad in a patch
        # of the layout, after a re-solve too; a quad size too small is an InputError (a ValueError).
        shape = qm.make_shape("frame", resolution=3)
        args = (shape["vertices"], (shape["face_sizes"], shape["face_indices"]), shape["sharp_edges"])
        session = qm.LayoutSession(*args, {"alpha": 5.0})
        for alpha in (5.0, 0.5):
            result = session.resolve(alpha) if alpha != 5.0 else session.result()
            self.assertTrue(result["layout"]["valid"])
            quads = session.quad_mesh(2.0)
            stats = quads["stats"]
            self.assertEqual(quads["quads"].shape, (stats["quads"], 4))
            self.assertEqual(quads["vertices"].shape, (stats["vertices"], 3))
            self.assertEqual(quads["uv"].shape, (stats["quads"], 4, 2))
            self.assertEqual(stats["euler_characteristic"], 0)
            self.assertEqual((stats["boundary_edges"], stats["non_manifold_edges"], stats["flipped_quads"]), (0, 0, 0))
            edges = {tuple(sorted((int(q[k]), int(q[(k + 1) % 4])))) for q in quads["quads"] for k in range(4)}
            self.assertEqual(len(quads["vertices"]) - len(edges) + len(quads["quads"]), 0)
            self.assertEqual(set(quads["patch"].tolist()), set(range(result["layout"]["patches"])))
            self.assertGreaterEqual(quads["uv"].min(), 0.0)
            self.assertLessEqual(quads["uv"].max(), 1.0)
            # Each vertex in an input triangle: its weights there give it back (the frame's faces are flat).
            weights, corners = quads["source_weights"], quads["source_vertices"]
            self.assertEqual(weights.shape, (stats["vertices"], 3))
            self.assertGreaterEqual(weights.min(), 0.0)
            self.assertLess(abs(weights.sum(axis=1) - 1).max(), 1e-12)
            rebuilt = np.einsum("vk,vkc->vc", weights, shape["vertices"][corners])
            self.assertLess(abs(rebuilt - quads["vertices"]).max(), 1e-9)
            self.assertEqual(quads["source_face"].shape, (stats["quads"],))
            self.assertGreaterEqual(quads["source_face"].min(), 0)
        finer = session.quad_mesh(1.0)["stats"]["quads"]
        self.assertGreater(finer, 3 * stats["quads"])  # about 4x
        with self.assertRaisesRegex(ValueError, "choose a larger quad size"):
            session.quad_mesh(1e-4)
        with self.assertRaisesRegex(ValueError, "quad size must be a positive number"):
            session.quad_mesh(0.0)

    def test_openblas_runs_one_thread_during_a_run_and_gets_its_count_back(self):
        # As the CLI runs it: its idle workers would spin on Blender's other core, and the rounding
        # of a folded map's factorizations would differ from the CLI's.
        try:
            blas = ctypes.CDLL("libopenblas.so.0", mode=ctypes.RTLD_GLOBAL)
        except OSError:
            self.skipTest("OpenBLAS is not this machine's BLAS")
        blas.openblas_set_num_threads(2)
        self.assertEqual(blas.openblas_get_num_threads(), 2)
        during = []
        shape = qm.make_shape("frame", resolution=3)
        args = (shape["vertices"], (shape["face_sizes"], shape["face_indices"]), shape["sharp_edges"])
        session = qm.LayoutSession(*args, {"alpha": 5.0},
                                   progress=lambda stage, f: during.append(blas.openblas_get_num_threads()))
        self.assertTrue(during)
        self.assertEqual(set(during), {1})
        self.assertEqual(blas.openblas_get_num_threads(), 2)
        during.clear()
        session.resolve(1.0, progress=lambda stage, f: during.append(blas.openblas_get_num_threads()))
        self.assertTrue(during)
        self.assertEqual(set(during), {1})
        self.assertEqual(blas.openblas_get_num_threads(), 2)

    def test_a_failed_check_inside_coin_or_is_left_and_the_process_lives(self):
        # Debian builds COIN-OR with its assertions on; one that failed called abort(), which inside
        # Blender would end Blender. A probe library preloaded into a Python with the module fails
        # one in CBC's search or in the relaxation's simplex: the guarded call is left, the matching
        # goes on with the local search, and SIGABRT outside the solver calls still ends the process.
        probe = os.environ.get("QUADMATCH_ASSERT_PROBE_LIBRARY")
        if not probe:
            self.skipTest("QUADMATCH_ASSERT_PROBE_LIBRARY not set (ctest sets it)")
        script = textwrap.dedent("""
            import json, os, sys
            import _native as qm
            mesh = qm.read_mesh(sys.argv[1])
            for attempt in range(2):
                stats = qm.run_layout(mesh["vertices"], (mesh["face_sizes"], mesh["face_indices"]), None, {})
                print(json.dumps({"matching": stats["matching"], "valid": stats["layout"]["valid"]}), flush=True)
            if sys.argv[2] == "abort":
                os.abort()
            """)
        tetra = os.path.join(os.path.dirname(__file__), "..", "data", "tetra.obj")
        for where in ("cbc", "clp", "cbc-once", None):
            with self.subTest(where=where):
                env = dict(os.environ, LD_PRELOAD=probe)
                env.pop("QUADMATCH_ASSERT_PROBE", None)
                if where:
                    env["QUADMATCH_ASSERT_PROBE"] = where
                done = subprocess.run([sys.executable, "-c", script, tetra, "abort" if where == "cbc" else "stay"],
                                      env=env, capture_output=True, text=True, timeout=120)
                runs = [json.loads(line) for line in done.stdout.splitlines()]
                self.assertEqual(len(runs), 2, done.stderr[-800:])
                for attempt, run in enumerate(runs):
                    self.assertTrue(run["valid"])
                    if where == "cbc-once":  # searched again with Dantzig's pricing; the second run is plain
                        self.assertEqual(run["matching"]["status"], "optimal")
                        self.assertEqual(bool(run["matching"]["retried_library_check"]), attempt == 0)
                        self.assertEqual(run["matching"]["failed_library_check"], "")
                    elif where:
                        self.assertEqual(run["matching"]["status"], "time_limit")
                        self.assertTrue(run["matching"]["failed_library_check"])
                        self.assertIn("a check inside the integer-program solver (COIN-OR) failed",
                                      run["matching"]["message"])
                    else:
                        self.assertEqual(run["matching"]["status"], "optimal")
                        self.assertEqual(run["matching"]["failed_library_check"], "")
                if where:
                    self.assertIn("the probe's check", done.stderr)  # glibc's message, on the standard error
                self.assertEqual(done.returncode, -6 if where == "cbc" else 0, done.stderr[-800:])
