"""CLI contract: exit 0 on success, 2 on bad input with one line 'error: ...' on stderr, 3 for a stage
not implemented yet, never a signal. Usage: test_cli.py PATH/TO/quadmatch"""

import json
import math
import os
import subprocess
import sys
import tempfile
import time
import unittest
from pathlib import Path

CLI = None
DATA = Path(__file__).resolve().parent.parent / "data"
SHARED = Path(__file__).resolve().parents[3] / "shared" / "meshes"
KNOWN_DEFECTIVE = {"beetle_coarse.obj": "non-manifold edge", "buddha.off": "non-manifold vertex"}
# A CLI built with the sanitizers (README, "Sanitizers"; ctest sets it) runs several times slower.
SANITIZED = bool(os.environ.get("QUADMATCH_SANITIZED"))


def run(*args):
    return subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, timeout=3000 if SANITIZED else 300)


def layout_with_stats(test, mesh, *options):
    """`layout` on a shared mesh (the test is skipped without it): the run and its stats."""
    if not mesh.exists():
        test.skipTest("../shared/meshes not present")
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "stats.json"
        result = run("layout", mesh, *options, "--stats", stats)
        test.assertEqual(result.returncode, 0, result.stderr)
        return result, json.loads(stats.read_text())


class Contract(unittest.TestCase):
    def assertBadInput(self, result, fragment=""):
        self.assertGreaterEqual(result.returncode, 0, f"killed by signal {-result.returncode}")
        self.assertEqual(result.returncode, 2, result.stderr)
        lines = result.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, result.stderr)
        self.assertTrue(lines[0].startswith("error: "), lines[0])
        self.assertIn(fragment, lines[0])

    def test_broken_files_exit_2_with_one_line(self):
        cases = {
            "truncated.off": "truncated", "nan.obj": "non-finite", "inf.off": "non-finite",
            "beyond_float.obj": "beyond single precision", "beyond_float.off": "beyond single precision",
            "out_of_range.obj": "refers to vertex", "out_of_range.off": "refers to vertex",
            "nonmanifold.obj": "non-manifold edge", "bowtie.obj": "non-manifold vertex", "empty.obj": "empty",
            "inconsistent.obj": "oriented inconsistently", "duplicate.obj": "duplicates",
            "zero_area.obj": "zero area", "flat_closed.obj": "is closed but flat", "garbage.ply": "cannot parse", "missing.obj": "cannot open",
            "degenerate_face.obj": "more than once", "two_corner_face.obj": "a face needs at least 3",
            "points_only.obj": "no faces (points or edges only)",
            "faces_first.ply": "its vertex element comes after another",
            "vertex_list.ply": "a list property ('extra') in its vertex element",
            "int_coordinates_le.ply": "has binary int vertex coordinates",
        }
        for name, fragment in cases.items():
            for command in ("info", "layout"):
                with self.subTest(file=name, command=command):
                    self.assertBadInput(run(command, DATA / name), fragment)
        for command in ("info", "layout"):  # a folder given as the mesh
            self.assertBadInput(run(command, DATA), "is a directory, not a mesh file")

    def test_mangled_ply_off_and_obj_files_exit_2_with_one_line(self):
        # Byte-level fuzz of the test files: OpenMesh's readers crashed (a mangled 'element' line),
        # hung (an ascii int '0nan'; an OFF without its counts) or allocated without end (an element
        # count '.') on these, printing "Unsupported entry type" millions of times. Each is now named
        # before the reader sees it.
        ply = (DATA / "tetra.ply").read_text()
        binary = (DATA / "far_square_le.ply").read_bytes()
        cases = [("a.ply", ply.replace("0 1 0\n", "0 1nan 0\n", 1), "has '1nan' where its float 'y' is"),
                 ("b.ply", ply.replace("element vertex", "e.ement vertex"), "header line 3 ('e.ement vertex 4') is no"),
                 ("c.ply", ply.replace("element face 4", "element face ."), "the element count is no number"),
                 ("d.ply", ply.split("end_header")[0], "no 'end_header' line"),
                 ("e.ply", ply.replace("property float y", "property flaot y"), "header line 5 ('property flaot y')"),
                 ("f.ply", ply.rsplit("\n", 3)[0] + "\n", "the file ends in record 2 of its face element (of 4)"),
                 ("g.ply", binary[:len(binary) - 7], "it is truncated"),
                 ("a.off", "OFF\n4", "its header has no vertex, face and edge counts"),
                 ("b.off", "OFF\n4 x 0\n", "its header's face count 'x' is no whole number"),
                 ("c.off", (DATA / "tetra.off").read_text().replace("1 0 0", "1 0o 0", 1),
                  "vertex 1 ('1 ...') is not a line of 3 or more numbers"),
                 ("d.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n", "it declares 4 vertices but ends after 2: it is truncated"),
                 # A vertex line cut short: the lines after it shift, and one became a face of -4e38 corners
                 # (the reader allocated until the machine killed it).
                 ("e.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0\n3 0 1 3\n0 -4e38 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n",
                  "vertex 2 ('0') is not a line of 3 or more numbers"),
                 ("f.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n-4 0 1 2\n", "face 0 starts with '-4', not its number of corners"),
                 ("h.ply", ply.replace("format ascii 1.0", "format ascii \x01.0"), "header line 2 ('format ascii ?.0') is no"),
                 # A corner without its vertex index: the OBJ reader's assertion (a signal).
                 ("a.obj", (DATA / "tetra.obj").read_text().replace("f 1", "f /1", 1),
                  "face corner '/1' is not v, v/vt, v//vn or v/vt/vn")]
        with tempfile.TemporaryDirectory() as tmp:
            for name, text, fragment in cases:
                path = Path(tmp) / name
                if isinstance(text, bytes):
                    path.write_bytes(text)
                else:
                    path.write_text(text)
                for command in ("info", "layout"):
                    with self.subTest(file=name, command=command):
                        self.assertBadInput(run(command, path), fragment)

    def test_stats_total_counts_every_remedy(self):
        # Block at 45 degrees: the other guidance (discarded), then regrown graphs (kept). A kept
        # regrown graph took over the run's timings but for three names, and a discarded unfolded
        # run's seconds went missing: total 4.2 s of a 6.2 s run (Sharp sphere at 30 degrees: 54 of
        # 70). Its first run's matching relaxes conflicts, which no unfolding of its flips mends: that
        # run is not unfolded any more (it took 1.3 s of 6.6 for nothing).
        start = time.monotonic()
        _, stats = layout_with_stats(self, SHARED / "block.off", "--sharp-angle", "45", "--time-limit", "30")
        wall = time.monotonic() - start
        timings = stats["timings_s"]
        self.assertTrue(stats["graph"]["spiral_stop_lifted_kept"] or stats["graph"].get("longer_isolines_kept"))
        self.assertIn("other_guidance", timings)
        self.assertFalse(stats["field"]["other_guidance_kept"])
        self.assertNotIn("unfolded_flips", timings)
        self.assertGreater(timings["total"], 0.9 * wall - 0.3, timings)
        self.assertLessEqual(timings["total"], wall)

    def test_form_feeds_and_vertical_tabs_separate_numbers(self):
        # Byte-level fuzz: a form feed at the end of an ascii PLY face line hung `info` (the structure
        # check took it for an empty token and never moved on); in an OFF vertex line it was refused.
        # Both are white space, as for the readers: the tetrahedron is read.
        ply = (DATA / "tetra.ply").read_text().replace("1 0 0\n", "1\f0\v0\n", 1).replace("3 0 1 3\n", "3 0 1 3 \f\n", 1)
        off = (DATA / "tetra.off").read_text().replace("1 0 0", "1\f0\v0", 1)
        with tempfile.TemporaryDirectory() as tmp:
            for name, text in (("ff.ply", ply), ("ff.off", off)):
                with self.subTest(file=name):
                    path = Path(tmp) / name
                    path.write_text(text)
                    result = subprocess.run([CLI, "info", path], capture_output=True, text=True, timeout=30)
                    self.assertEqual(result.returncode, 0, result.stderr)
                    self.assertRegex(result.stdout, r"vertices:\s+4\n")
                    self.assertRegex(result.stdout, r"faces:\s+4 \(tri\)")

    def test_bad_options_exit_2(self):
        self.assertBadInput(run("layout", DATA / "tetra.obj", "--alpha", "-1"), "alpha")
        self.assertBadInput(run("layout", DATA / "tetra.obj", "--stop-after", "nothing"), "unknown stage")
        self.assertBadInput(run("layout", DATA / "tetra.obj", "--rho", "abc"))
        self.assertBadInput(run("layout", DATA / "tetra.obj", "--mip-gap", "1.5"), "mip-gap")
        self.assertBadInput(run("layout", DATA / "tetra.obj", "--dipole-radius", "2"), "dipole-radius")
        self.assertBadInput(run("layout", DATA / "tetra.obj", "--spike-defect", "0"), "spike-defect")
        self.assertBadInput(run("layout", DATA / "tetra.obj", "--max-irregular", "1.5"), "max-irregular")
        self.assertBadInput(run("solve", DATA / "tetra.obj", "--mip-gap", "-0.1"), "mip-gap")
        self.assertBadInput(run("layout", DATA / "tetra.obj", "--sharp-edges", DATA / "missing.txt"))
        # Numbers out of range or not numbers: one line each (alpha 1e308 had aborted in CBC's
        # simplex; a NaN curvature alignment gave a layout of a field of NaNs).
        for options, fragment in [(["--alpha", "1e308"], "alpha must be in [0, 1e6], got 1e+308"),
                                  (["--curvature-alignment", "nan"], "curvature-alignment"),
                                  (["--sharp-angle", "nan"], "sharp-angle"), (["--rho", "inf"], "rho"),
                                  (["--sizing", "1e-9"], "sizing must be at least 1e-6")]:
            with self.subTest(options=options):
                self.assertBadInput(run("layout", DATA / "icosahedron.obj", *options), fragment)
        with tempfile.TemporaryDirectory() as tmp:
            graph = Path(tmp) / "graph.json"
            self.assertEqual(run("layout", DATA / "icosahedron.obj", "--stop-after", "graph", "--graph-out", graph).returncode, 0)
            self.assertBadInput(run("solve", graph, "--alpha", "1e308"), "alpha must be in [0, 1e6]")
        self.assertBadInput(run("frobnicate"))
        self.assertBadInput(run("generate", "cube", "-o", "/tmp/cube.off"), "generate writes OBJ")

    def test_parameterization_of_collapsed_triangles_names_the_thinnest(self):
        # A sphere thinned to 1e-4 with a region squeezed towards a point (from the fuzz): triangles
        # 1e-10 as high as long leave the parameterization's system indefinite. Bad input that names
        # the thinnest and what to do, not an internal error (exit 4).
        self.assertBadInput(run("layout", DATA / "thin_collapsed_sphere.obj"),
                            "at triangles too thin for it: the thinnest, of face 65 (vertices 37, 45, 38)")

    def test_isolines_too_short_to_meet_say_so(self):
        # An lmax-factor so small that every isoline stops at once: ports left open, a layout that is
        # not valid, and the reason names the option (before: only "the graph has no perfect matching").
        _, stats = layout_with_stats(self, DATA / "icosahedron.obj", "--lmax-factor", "1e-3")
        self.assertFalse(stats["layout"]["valid"])
        self.assertIn("32 of 32 isolines stopped at their longest length, Lmax", stats["layout"]["invalid_because"])
        self.assertIn("--lmax-factor", stats["layout"]["invalid_because"])
        # With the default, the same mesh is valid.
        _, stats = layout_with_stats(self, DATA / "icosahedron.obj")
        self.assertTrue(stats["layout"]["valid"])

    def test_address_space_limit_is_said_not_hung(self):
        # Under ulimit -v 250 MB even an icosahedron hung inside OpenBLAS (it retries a failed buffer
        # allocation forever): now one line naming the limit, exit 4. With room for the buffer, which is
        # reserved before the run, it runs (at 350 MB a 112k-triangle mesh hung; it now either runs or
        # is out of memory).
        import resource

        if SANITIZED:
            self.skipTest("the sanitizers' shadow memory needs more address space than these limits")

        def limited(megabytes, mesh=DATA / "icosahedron.obj"):
            def apply():
                resource.setrlimit(resource.RLIMIT_AS, (megabytes << 20, resource.RLIM_INFINITY))
            return subprocess.run([CLI, "layout", str(mesh)], capture_output=True, text=True, timeout=120,
                                  preexec_fn=apply)

        small = limited(256)
        self.assertEqual(small.returncode, 4, small.stderr)
        lines = small.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, small.stderr)
        self.assertTrue(lines[0].startswith("error: the address-space limit (ulimit -v) is 256 MB, below the 512 MB"),
                        lines[0])
        roomy = limited(1024)
        self.assertEqual(roomy.returncode, 0, roomy.stderr)
        # Out of memory inside CHOLMOD: one line on stderr, exit 4, and nothing of CHOLMOD's own on
        # stdout (it printed 'CHOLMOD error: out of memory' there; Eigen's wrapper then read its null
        # factor, and 447k triangles at 600 MB crashed in 1 of 3 runs).
        with tempfile.TemporaryDirectory() as tmp:
            sphere = Path(tmp) / "sphere.obj"
            self.assertEqual(run("generate", "sphere", "--resolution", "150", "-o", sphere).returncode, 0)
            short = limited(700, sphere)
            self.assertEqual(short.returncode, 4, short.stderr)
            self.assertEqual(short.stderr.strip(), "error: out of memory")
            self.assertEqual(short.stdout, "")

    def test_integer_search_primal_simplex_does_not_abort(self):
        # Elk (shared) with one vertex pulled out into a needle (fuzz seed 11), creases at 20 degrees,
        # a 10 s limit: a later round of CBC's search re-solved a node with Clp's primal simplex, whose
        # steepest-edge pricing failed an assertion (ClpPrimalColumnSteepest.cpp:729) and Debian's Clp
        # aborted the process (SIGABRT, 5 of 5 runs). Now a layout or a reason, never a signal.
        mesh = SHARED / "elk.off"
        if not mesh.exists():
            self.skipTest("../shared/meshes not present")
        tokens = mesh.read_text().split()
        n_vertices, n_faces = int(tokens[1]), int(tokens[2])
        vertices = [tokens[4 + 3 * k:7 + 3 * k] for k in range(n_vertices)]
        vertices[1386][0] = "243.436196"  # was 83.809097
        faces, at = [], 4 + 3 * n_vertices
        for _ in range(n_faces):
            count = int(tokens[at])
            faces.append(tokens[at + 1:at + 1 + count])
            at += 1 + count
        with tempfile.TemporaryDirectory() as tmp:
            needle = Path(tmp) / "elk_needle.obj"
            needle.write_text("".join(f"v {' '.join(v)}\n" for v in vertices) +
                              "".join(f"f {' '.join(str(int(i) + 1) for i in f)}\n" for f in faces))
            result = run("layout", needle, "--sharp-angle", "20", "--time-limit", "10", "-o", Path(tmp) / "out.obj")
            self.assertIn(result.returncode, (0, 1), result.stderr[-500:])

    def test_a_failed_check_inside_a_library_is_one_line_not_a_signal(self):
        # Debian builds COIN-OR with its assertions on: one that fails (a probe library preloaded
        # into the CLI stands for it) ends the run with one line and exit 4, not SIGABRT.
        probe = os.environ.get("QUADMATCH_ASSERT_PROBE_LIBRARY")
        if not probe:
            self.skipTest("QUADMATCH_ASSERT_PROBE_LIBRARY not set (ctest sets it, but for a sanitizer build)")
        mesh = DATA / "icosahedron.obj"
        for fail in (False, True):
            with self.subTest(fail=fail):
                env = dict(os.environ, LD_PRELOAD=probe)
                env.pop("QUADMATCH_ASSERT_PROBE", None)
                if fail:
                    env["QUADMATCH_ASSERT_PROBE"] = "1"
                result = subprocess.run([CLI, "info", mesh], env=env, capture_output=True, text=True, timeout=60)
                if not fail:
                    self.assertEqual(result.returncode, 0, result.stderr)
                    continue
                self.assertEqual(result.returncode, 4, f"exit {result.returncode}: {result.stderr}")
                lines = result.stderr.strip().splitlines()
                self.assertEqual(len(lines), 1, result.stderr)
                self.assertTrue(lines[0].startswith("error: internal: a check inside a library failed ("), lines[0])
                self.assertIn("assert_probe.cpp", lines[0])
                self.assertEqual(result.stdout, "")

    def test_a_failed_check_inside_the_matching_solver_is_left_and_the_run_goes_on(self):
        # Inside the matching's solver calls (CBC's search, the relaxation's simplex) a failed check
        # leaves the call. A search is made again with Dantzig's pricing; when that fails too, or the
        # relaxation did, the local search's matching stands for the search's, with a warning, and
        # the layout is made (the probe library preloaded fails one there; tetra needs CBC).
        probe = os.environ.get("QUADMATCH_ASSERT_PROBE_LIBRARY")
        if not probe:
            self.skipTest("QUADMATCH_ASSERT_PROBE_LIBRARY not set (ctest sets it, but for a sanitizer build)")
        for where in ("cbc", "clp", "cbc-once", None):
            with self.subTest(where=where), tempfile.TemporaryDirectory() as tmp:
                env = dict(os.environ, LD_PRELOAD=probe)
                env.pop("QUADMATCH_ASSERT_PROBE", None)
                if where:
                    env["QUADMATCH_ASSERT_PROBE"] = where
                stats = Path(tmp) / "stats.json"
                result = subprocess.run([CLI, "layout", DATA / "tetra.obj", "--stats", stats], env=env,
                                        capture_output=True, text=True, timeout=120)
                self.assertEqual(result.returncode, 0, result.stderr)
                self.assertIn("valid (0 non-quad)", result.stdout)
                matching = json.loads(stats.read_text())["matching"]
                if where in (None, "cbc-once"):
                    # Once: the search is made again with Dantzig's pricing, and solves the program.
                    self.assertEqual(matching["status"], "optimal")
                    self.assertEqual(matching["failed_library_check"], "")
                    self.assertEqual("assert_probe.cpp" in matching["retried_library_check"], where is not None)
                    self.assertNotIn("warning:", result.stdout)
                    continue
                self.assertEqual(matching["status"], "time_limit")
                self.assertIn("assert_probe.cpp", matching["failed_library_check"])
                self.assertIn("warning: a check inside the integer-program solver (COIN-OR) failed (", result.stdout)
                self.assertIn("the best conflict-free matching found without it is returned", result.stdout)
                self.assertEqual(result.stderr, "")

    def test_outputs_never_overwrite_inputs_or_each_other(self):
        # `-o mesh.obj` on mesh.obj had overwritten the user's mesh; two outputs on one file, one the
        # other; an OBJ went into a '.off' file; and a full disk passed silently for the stats, the
        # curves and the graph (exit 0).
        with tempfile.TemporaryDirectory() as tmp:
            mesh = Path(tmp) / "mesh.obj"
            mesh.write_bytes((DATA / "icosahedron.obj").read_bytes())
            before = mesh.read_bytes()
            for options, fragment in [(["-o", mesh], "is the mesh read: it would be overwritten"),
                                      (["--uv-out", Path(tmp) / "." / "mesh.obj"], "is the mesh read"),
                                      (["-o", Path(tmp) / "a.obj", "--stats", Path(tmp) / "a.obj"],
                                       "-o and --stats name the same file"),
                                      (["-o", Path(tmp) / "a.off"], "-o writes OBJ: name the output '.obj'")]:
                with self.subTest(options=options):
                    self.assertBadInput(run("layout", mesh, *options), fragment)
            self.assertEqual(mesh.read_bytes(), before)
            if Path("/dev/full").exists():
                for option in ("--stats", "--curves", "--graph-out", "-o"):
                    with self.subTest(option=option):
                        self.assertBadInput(run("layout", mesh, option, "/dev/full"), "could not write all of '/dev/full'")

    def test_cracks_of_zero_width(self):
        # A vertex duplicated for one triangle: laid out as a boundary, with a warning that names it.
        result = run("layout", DATA / "crack.obj")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("warning: boundary vertex 5 at (1, 1, 0) is the tip of a crack of zero width", result.stdout)
        # Inside a cube's face the combing broke its 45-degree ties unlike the field's indices and the
        # parameterization failed (a bad-input error that named the crack); since the jumps are read
        # against the field's own turns it is laid out, a valid layout round the crack.
        result = run("layout", DATA / "cube_crack.obj")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("warning: boundary vertex 2 at (0, 0.166667, 0.166667) is the tip of a crack", result.stdout)
        self.assertIn("valid (0 non-quad)", result.stdout)

    def test_creases_that_fix_every_corner(self):
        # An icosahedron (Blender's ico sphere, 1 subdivision) with every edge above 30 degrees sharp.
        # Left whole (--no-feature-split), its creases fix every corner, its Hessian's two free
        # unknowns are zero but for rounding (-3e-16), and the factorization failed ("internal:
        # parameterization: factorization failed", exit 4); now it lays out, the creases let go where
        # the layout cannot follow them. By default each face, a facet bounded by creases, is split at
        # its centroid: 3 quads per face, every crease kept.
        result = run("layout", DATA / "icosahedron.obj", "--sharp-angle", "30", "--no-feature-split")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("valid (0 non-quad)", result.stdout)
        result = run("layout", DATA / "icosahedron.obj", "--sharp-angle", "30")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("layout: 60 patches, valid (0 non-quad)", result.stdout)

    def test_boolean_ngons(self):
        # Blender's Boolean modifier (a cube minus a cylinder) leaves the faces round the hole as
        # concave n-gons; their fans from the first corner overlapped, and the intake said "non-manifold
        # edge between vertices 1 and 5". They are cut by ear clipping now.
        mesh = DATA / "cube_boolean_hole.obj"
        self.assertGreater(max(len(line.split()) - 1 for line in mesh.read_text().splitlines() if line.startswith("f ")), 20)
        _, stats = layout_with_stats(self, mesh, "--sharp-angle", "30")
        self.assertEqual(stats["input"]["genus"], 1)
        self.assertEqual(stats["input"]["triangles"], 144)  # 40 polygons, sum of (corners - 2)
        self.assertTrue(stats["layout"]["valid"], stats["layout"].get("invalid_because"))
        self.assertEqual(stats["layout"]["uv_flipped"], 0)

    def test_flipped_uvs_of_a_valid_layout_are_reported(self):
        # Screwdriver at 45 degrees (shared): valid, but one patch beside a fold at a crease's tip has
        # two corners at one uv, and its UV triangles flip. The stats name the patches, the summary
        # line says so.
        result, stats = layout_with_stats(self, SHARED / "screwdriver.off", "--sharp-angle", "45")
        layout = stats["layout"]
        self.assertTrue(layout["valid"])
        self.assertGreater(layout["uv_flipped"], 0)
        self.assertGreater(len(layout["uv_flipped_patches"]), 0)
        self.assertTrue(all(0 <= p < layout["patches"] for p in layout["uv_flipped_patches"]))
        self.assertIn(f"{layout['uv_flipped']} flipped UV triangles in patch", result.stdout)

    def test_constraints_at_odd_angles_are_reported_with_the_cause(self):
        # A subdivided cube, poked, with every face its own random material and the material
        # boundaries as constraints (found by fuzzing the add-on): 212 of 324 edges, 65 faces with two
        # of them at 45 degrees. The combing failed on its ties (internal, exit 4; then a bad-input
        # error); now the parameterization is made, folded where the constraints disagree, and the
        # layout is reported not valid with the cause and what to do.
        result = run("layout", DATA / "poked_cube_material_jumble.obj", "--sharp-edges",
                     DATA / "poked_cube_material_jumble.sharp")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("NOT valid", result.stdout)
        self.assertIn("the 212 sharp edges constrain it more than it can follow (65 faces have two of them neither "
                      "parallel nor at right angles); mark fewer edges sharp", result.stdout)

    def test_folded_patch_has_no_corner_angle_rsd(self):
        # A right triangle poked near its right angle (0.12 along each leg): its one patch is folded
        # in uv, one corner collapsed and the others averaging 0 degrees, so the RSD of its corner
        # angles is null, on purpose (it was a NaN that the JSON writer turned into null, and the
        # add-on's summary failed on it). (Poked at (0.354, -0.354) it folded so too until the cut
        # kept the edges across which the combing jumps at a cone the field's index did not see.)
        with tempfile.TemporaryDirectory() as tmp:
            stats = Path(tmp) / "stats.json"
            result = run("layout", DATA / "poked_right_triangle.obj", "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            layout = json.loads(stats.read_text())["layout"]
            self.assertFalse(layout["valid"])
            self.assertIsNone(layout["rsd_angles_percent"])
            self.assertTrue(all(isinstance(a, int) for b in layout["bad_patches"] for a in b["distorted_angles_deg"]))

    def test_far_from_the_origin(self):
        # 2e12 out, where a double resolves 2e-4 of the L-shape: a warning, and where the
        # parameterization fails outright a bad-input error that names the cause (was internal, exit 4).
        result = run("layout", DATA / "far_lshape.obj", "--stop-after", "field")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("warning: the mesh lies 2e+12 from the origin", result.stdout)
        self.assertBadInput(run("layout", DATA / "far_lshape.obj", "--field-guidance", "surface", "--sharp-angle", "45"),
                            "from the origin against a size of 2.83: a double resolves only 0.00016 of its size")

    def test_given_field_file(self):
        with tempfile.TemporaryDirectory() as tmp:
            field = Path(tmp) / "field.txt"
            field.write_text("# one direction per face\n1 0 0\n0 1 0\n")  # the tetrahedron has 4 faces
            self.assertBadInput(run("layout", DATA / "tetra.obj", "--field-in", field), "2 directions but the mesh has 4")
            field.write_text("1 0 0\n1 0 zero\n1 0 0\n1 0 0\n")
            self.assertBadInput(run("layout", DATA / "tetra.obj", "--field-in", field), "line 2")
            self.assertBadInput(run("layout", DATA / "tetra.obj", "--field-in", Path(tmp) / "missing.txt"),
                                "cannot open field file")
            field.write_text("1 0.2 0.1\n" * 4)
            stats = Path(tmp) / "stats.json"
            result = run("layout", DATA / "tetra.obj", "--field-in", field, "--stop-after", "field", "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertEqual(json.loads(stats.read_text())["field"]["index_sum4"], 8)
            # Any scale of a direction is the direction (1e200 had overflowed and read as zero).
            field.write_text("1e200 2e199 1e199\n" * 4)
            result = run("layout", DATA / "tetra.obj", "--field-in", field, "--stop-after", "field", "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertEqual(json.loads(stats.read_text())["field"]["index_sum4"], 8)

    def test_pair_radius_without_a_solved_field_says_so(self):
        # --dipole-radius changes a solved field; a field the quads or a file fix cannot change, and
        # the run says so (stdout and stats) instead of ignoring the option silently.
        with tempfile.TemporaryDirectory() as tmp:
            mesh, field, stats = Path(tmp) / "cube.obj", Path(tmp) / "field.txt", Path(tmp) / "stats.json"
            field.write_text("1 0.2 0.1\n" * 4)
            self.assertEqual(run("generate", "cube", "-o", mesh, "--quads", "--resolution", 4).returncode, 0)
            cases = [(mesh, [], "follows the quads"), (DATA / "tetra.obj", ["--field-in", field], "field is given"),
                     (mesh, ["--no-quad-structure"], "")]
            for path, options, reason in cases:
                with self.subTest(options=options):
                    result = run("layout", path, *options, "--dipole-radius", "0.05", "--stop-after", "field",
                                 "--stats", stats)
                    self.assertEqual(result.returncode, 0, result.stderr)
                    because = json.loads(stats.read_text())["field"]["pairs_not_cancelled_because"]
                    if reason:
                        self.assertIn(reason, because)
                        self.assertIn("note: --dipole-radius had no effect: " + because, result.stdout)
                    else:
                        self.assertEqual(because, "")
                        self.assertNotIn("note:", result.stdout)

    def test_layout_notes_jagged_boundary_rims(self):
        # A strip whose rim is a comb of one-cell teeth (as a scan's hole is jagged): its steps of
        # opposite corners are counted in the stats and named in a note that says what to do.
        with tempfile.TemporaryDirectory() as tmp:
            stats = Path(tmp) / "stats.json"
            result = run("layout", DATA / "comb_rim.obj", "--stop-after", "field", "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertIn("note: 1 boundary loops have jagged rims (26 corners, 11 pairs", result.stdout)
            self.assertIn("Fill Holes", result.stdout)
            rims = json.loads(stats.read_text())["field"]["jagged_rims"]
            self.assertEqual((rims["loops"], rims["corners"], rims["step_pairs"]), (1, 26, 11))
            square = Path(tmp) / "square.obj"
            self.assertEqual(run("generate", "square", "-o", square).returncode, 0)
            result = run("layout", square, "--stop-after", "field")
            self.assertNotIn("jagged", result.stdout)

    def test_layout_prints_the_intake_warnings(self):
        # A safe repair (here a dropped unused vertex) is printed by `layout` as by `info`, not only
        # kept in the stats.
        with tempfile.TemporaryDirectory() as tmp:
            mesh, stats = Path(tmp) / "cube.obj", Path(tmp) / "stats.json"
            self.assertEqual(run("generate", "cube", "-o", mesh, "--quads", "--resolution", 2).returncode, 0)
            with open(mesh, "a") as f:
                f.write("v 9 9 9\n")
            for command in (["info"], ["layout", "--stop-after", "field", "--stats", stats]):
                with self.subTest(command=command[0]):
                    result = run(command[0], mesh, *command[1:])
                    self.assertEqual(result.returncode, 0, result.stderr)
                    self.assertIn("warning: dropped 1 unused vertices", result.stdout)
            self.assertEqual(json.loads(stats.read_text())["input"]["warnings"], ["dropped 1 unused vertices"])
            result = run("layout", DATA / "tetra.obj", "--stop-after", "field")
            self.assertNotIn("warning:", result.stdout)

    def test_given_parameterization_file(self):
        with tempfile.TemporaryDirectory() as tmp:
            uv, stats = Path(tmp) / "uv.obj", Path(tmp) / "stats.json"
            # The tetrahedron's 4 vertices are too few for its 8 quarter turns of index, so by default
            # its edges are split (the uv file is then that mesh: given back as the mesh, it works).
            split = Path(tmp) / "split.obj"
            result = run("layout", DATA / "tetra.obj", "--stop-after", "parameterization", "--uv-out", split,
                         "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertEqual(json.loads(stats.read_text())["input"]["region_split_edges"], 6)
            result = run("layout", split, "--uv-in", split, "--stop-after", "parameterization", "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertTrue(json.loads(stats.read_text())["parameterization"]["given"])
            result = run("layout", DATA / "tetra.obj", "--stop-after", "parameterization", "--uv-out", uv,
                         "--no-feature-split")
            self.assertEqual(result.returncode, 0, result.stderr)
            result = run("layout", DATA / "tetra.obj", "--uv-in", uv, "--stop-after", "parameterization",
                         "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            p = json.loads(stats.read_text())
            self.assertTrue(p["parameterization"]["given"])
            self.assertLess(p["parameterization"]["given_deviation"], 1e-6)
            self.assertEqual(p["parameterization"]["max_transition_error"], 0.0)
            self.assertEqual(p["field"]["index_sum4"], 8)
            lines = uv.read_text().splitlines()
            vt = [i for i, line in enumerate(lines) if line.startswith("vt ")]
            broken = list(lines)
            broken[vt[0]] = "vt 0.123 9.87"
            uv.write_text("\n".join(broken) + "\n")
            self.assertBadInput(run("layout", DATA / "tetra.obj", "--uv-in", uv), "not a periodic parameterization")
            # Mirrored (u and v swapped: before, every vertex a cone of index 8 and no perfect matching),
            # and scaled past what the integer grid holds: each said as what it is.
            def rewritten(change):
                return "\n".join("vt %r %r" % change(*map(float, line.split()[1:3])) if line.startswith("vt ")
                                 else line for line in lines) + "\n"
            for change, fragment in [(lambda u, v: (v, u), "the given uv is mirrored: 4 of 4 triangles"),
                                     (lambda u, v: (u * 1e-12, v * 1e-12), "units across the mesh's bounding diagonal, below"),
                                     (lambda u, v: (u * 1e14, v * 1e14), "is beyond 1e13")]:
                with self.subTest(fragment=fragment):
                    uv.write_text(rewritten(change))
                    self.assertBadInput(run("layout", DATA / "tetra.obj", "--uv-in", uv, "--no-feature-split"), fragment)
            uv.write_text(rewritten(lambda u, v: (u * 1e5 + 0.25, v * 1e5 - 7.0)))  # any scale in range
            result = run("layout", DATA / "tetra.obj", "--uv-in", uv, "--no-feature-split", "--stop-after",
                         "parameterization", "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertEqual(json.loads(stats.read_text())["field"]["index_sum4"], 8)
            uv.write_text("\n".join(line for line in lines if not line.startswith("f ")) + "\n")
            self.assertBadInput(run("layout", DATA / "tetra.obj", "--uv-in", uv), "uv for 0 faces but the mesh has 4")
            self.assertBadInput(run("layout", DATA / "tetra.obj", "--uv-in", DATA / "tetra.obj"), "no texture coordinate")
            self.assertBadInput(run("layout", DATA / "tetra.obj", "--uv-in", Path(tmp) / "missing.obj"), "cannot open")

    def test_given_parameterization_whose_rim_crosses_its_isolines(self):
        # A flat 16-gon given its own x, y as uv (Blender's filled circle with its default UV map) is
        # periodic, but its rim has no corner: the field's indices sum to 0, not 4 x 1, and the patches
        # at the rim cannot be quads. The reason says so. As one polygon it has no inner vertex (a rim
        # vertex is forced; before, no separatrix started anywhere and the run failed with "the matching
        # found no solution (blossom solution has no conflict)"); fanned from a centre vertex, that one.
        with tempfile.TemporaryDirectory() as tmp:
            rim = [(math.cos(2 * math.pi * k / 16), math.sin(2 * math.pi * k / 16)) for k in range(16)]
            polygon, fan, stats = Path(tmp) / "polygon.obj", Path(tmp) / "fan.obj", Path(tmp) / "stats.json"
            lines = [f"v {x} {y} 0" for x, y in rim] + [f"vt {0.5 + 0.5 * x} {0.5 + 0.5 * y}" for x, y in rim]
            polygon.write_text("\n".join(lines + ["f " + " ".join(f"{k}/{k}" for k in range(1, 17))]) + "\n")
            lines += ["v 0 0 0", "vt 0.5 0.5"]
            fan.write_text("\n".join(lines + [f"f 17/17 {k + 1}/{k + 1} {(k + 1) % 16 + 1}/{(k + 1) % 16 + 1}"
                                               for k in range(16)]) + "\n")
            for mesh in (polygon, fan):
                with self.subTest(mesh=mesh.name):
                    result = run("layout", mesh, "--uv-in", mesh, "--stats", stats)
                    self.assertEqual(result.returncode, 0, result.stderr)
                    layout = json.loads(stats.read_text())["layout"]
                    self.assertFalse(layout["valid"])
                    self.assertIn("indices sum to 0/4, not the 4/4", layout["invalid_because"])
                    self.assertIn("boundary does not follow its isolines", layout["invalid_because"])
                    result = run("layout", mesh, "--stats", stats)  # its own parameterization: 4 rim corners
                    self.assertEqual(result.returncode, 0, result.stderr)
                    layout = json.loads(stats.read_text())["layout"]
                    self.assertTrue(layout["valid"], layout.get("invalid_because"))
                    self.assertNotIn("invalid_because", layout)

    def test_info_json(self):
        result = run("info", DATA / "tetra.stl", "--json")
        self.assertEqual(result.returncode, 0, result.stderr)
        info = json.loads(result.stdout)
        self.assertEqual((info["vertices"], info["faces"], info["genus"]), (4, 4, 0))

    def test_layout_stats_and_not_implemented(self):
        with tempfile.TemporaryDirectory() as tmp:
            mesh, sharp = Path(tmp) / "cube.obj", Path(tmp) / "cube.sharp"
            self.assertEqual(run("generate", "cube", "-o", mesh, "--sharp-out", sharp, "--resolution", 4).returncode, 0)
            stats, field = Path(tmp) / "stats.json", Path(tmp) / "field.obj"
            result = run("layout", mesh, "--sharp-edges", sharp, "--stop-after", "field", "--stats", stats,
                         "--field-out", field)
            self.assertEqual(result.returncode, 0, result.stderr)
            data = json.loads(stats.read_text())
            self.assertEqual(data["field"]["count"], 8)
            self.assertTrue(all(s["valence"] == 3 for s in data["field"]["singularities"]))
            self.assertIn("total", data["timings_s"])
            self.assertGreater(data["peak_memory_mb"], 0)
            self.assertGreater(field.stat().st_size, 0)
            result = run("layout", mesh, "--sharp-edges", sharp, "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            data = json.loads(stats.read_text())
            self.assertEqual(data["completed_stage"], "layout")
            self.assertEqual((data["layout"]["patches"], data["layout"]["valid"]), (6, True))
            out = Path(tmp) / "layout.obj"
            self.assertEqual(run("layout", mesh, "--sharp-edges", sharp, "-o", out).returncode, 0)
            lines = out.read_text().splitlines()
            self.assertEqual(sum(line.startswith("g patch_") for line in lines), 6)
            uvs = [tuple(map(float, line.split()[1:3])) for line in lines if line.startswith("vt ")]
            self.assertTrue(uvs and all(-1e-9 <= u <= 1 + 1e-9 and -1e-9 <= v <= 1 + 1e-9 for u, v in uvs))

    def test_layout_obj_keeps_the_quads_the_layout_does_not_cut(self):
        # A quad cube laid out along its quads: its 6 patches are its faces, no curve cuts a quad, so
        # the OBJ has the input's 96 quads, each with the vertices of one input quad; a triangle
        # input stays triangles.
        with tempfile.TemporaryDirectory() as tmp:
            mesh, out, stats = Path(tmp) / "cube.obj", Path(tmp) / "layout.obj", Path(tmp) / "stats.json"
            self.assertEqual(run("generate", "cube", "-o", mesh, "--quads", "--resolution", 4).returncode, 0)
            result = run("layout", mesh, "-o", out, "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertEqual(json.loads(stats.read_text())["output"], {"faces": 96, "whole_input_polygons": 96})

            def faces_of(path):
                text = path.read_text().splitlines()
                points = [tuple(round(float(c), 6) for c in line.split()[1:4]) for line in text if line.startswith("v ")]
                return [frozenset(points[int(c.split("/")[0]) - 1] for c in line.split()[1:])
                        for line in text if line.startswith("f ")], text

            faces, text = faces_of(out)
            quads, _ = faces_of(mesh)
            self.assertEqual(len(quads), 96)
            self.assertEqual(sorted(map(sorted, faces)), sorted(map(sorted, quads)))
            self.assertEqual(sum(line.startswith("g patch_") for line in text), 6)
            self.assertEqual(run("generate", "cube", "-o", mesh, "--resolution", 4).returncode, 0)
            self.assertEqual(run("layout", mesh, "-o", out, "--stats", stats).returncode, 0)
            self.assertEqual(json.loads(stats.read_text())["output"]["whole_input_polygons"], 0)
            self.assertTrue(all(len(face) == 3 for face in faces_of(out)[0]))

    def test_quad_mesh_output(self):
        # The frame (genus 1): --quads writes a closed quad mesh of its topology, one group per
        # patch, with the stats' counts; --quad-size 2 has about a quarter of the quads. A quad size
        # that is not positive is bad input before any work; one far too small after the layout.
        with tempfile.TemporaryDirectory() as tmp:
            mesh, sharp = Path(tmp) / "frame.obj", Path(tmp) / "frame.sharp"
            quads, stats = Path(tmp) / "quads.obj", Path(tmp) / "stats.json"
            self.assertEqual(run("generate", "frame", "-o", mesh, "--sharp-out", sharp, "--resolution", 3).returncode, 0)
            counts = {}
            for size in (1, 2):
                result = run("layout", mesh, "--sharp-edges", sharp, "--quads", quads, "--quad-size", size,
                             "--stats", stats)
                self.assertEqual(result.returncode, 0, result.stderr)
                data = json.loads(stats.read_text())
                q = data["quad_mesh"]
                self.assertIn(f"quad mesh: {q['quads']} quads, {q['vertices']} vertices, {q['irregular_vertices']} "
                              "irregular", result.stdout)
                self.assertEqual((q["euler_characteristic"], q["boundary_edges"], q["non_manifold_edges"],
                                  q["flipped_quads"], q["degenerate_quads"]), (0, 0, 0, 0, 0))
                self.assertIn("quad_mesh", data["timings_s"])
                text = quads.read_text().splitlines()
                faces = [line.split()[1:] for line in text if line.startswith("f ")]
                self.assertEqual(len(faces), q["quads"])
                self.assertTrue(all(len(face) == 4 for face in faces))
                self.assertEqual(sum(line.startswith("v ") for line in text), q["vertices"])
                self.assertEqual(sum(line.startswith("g patch_") for line in text), data["layout"]["patches"])
                edges = {frozenset((f[k].split("/")[0], f[(k + 1) % 4].split("/")[0])) for f in faces for k in range(4)}
                self.assertEqual(q["vertices"] - len(edges) + q["quads"], 0)
                counts[size] = q["quads"]
            self.assertLess(abs(counts[2] / counts[1] - 0.25), 0.05)
            self.assertBadInput(run("layout", mesh, "--quads", quads, "--quad-size", 0),
                                "option quad-size must be a positive number")
            self.assertBadInput(run("layout", mesh, "--sharp-edges", sharp, "--quads", quads, "--quad-size", 1e-5),
                                "choose a larger quad size")
            self.assertBadInput(run("layout", mesh, "--quads", mesh), "is the mesh read: it would be overwritten")

    def test_keep_spiral_stop(self):
        # ABC 3 (shared), its field following its own curvature: with the spiral stop 47 ports have
        # no partner; the default grows the graph without it and gets a valid layout,
        # --keep-spiral-stop leaves the fewest ports open instead: a layout, not valid, with the
        # reason. (The guidance is fixed: with `auto`, the smoothed copy's field, tried after the
        # failure, has a layout with the spiral stop.)
        mesh = SHARED / "abc_00000003.off"
        _, data = layout_with_stats(self, mesh, "--field-guidance", "surface")
        self.assertTrue(data["layout"]["valid"])
        self.assertTrue(data["graph"]["spiral_stop_lifted_kept"])
        self.assertIn("cannot all be matched", data["graph"]["spiral_stop_matching"])
        result, data = layout_with_stats(self, mesh, "--field-guidance", "surface", "--keep-spiral-stop")
        self.assertFalse(data["graph"]["spiral_stop_lifted"])
        self.assertFalse(data["layout"]["valid"])
        self.assertGreater(data["matching"]["ports_left_open"], 0)
        self.assertIn("left without a separatrix", data["layout"]["invalid_because"])
        self.assertIn("NOT valid", result.stdout)
        self.assertIn("left without a separatrix", result.stdout)

    def test_pairs_kept_when_cancelling_them_leaves_no_valid_layout(self):
        # Bob (shared) with its singularity pairs cancelled as far apart as a fifth of the diagonal
        # (--dipole-radius 0.2) has no valid layout (measured). The run with the pairs kept (the
        # default's: 14 singularities, 38 patches) is valid and is kept; the stats say so.
        _, data = layout_with_stats(self, SHARED / "bob_tri.obj", "--dipole-radius", "0.2")
        self.assertTrue(data["field"]["pairs_kept_tried"])
        self.assertTrue(data["field"]["pairs_kept_kept"])
        self.assertEqual(data["field"]["cancelled_dipoles"], 0)
        self.assertEqual(data["field"]["count"], 14)
        self.assertTrue(data["layout"]["valid"])
        self.assertIn("pairs_kept", data["timings_s"])

    def test_no_isoline_back_into_its_own_port_is_an_edge(self):
        # Sharp sphere (shared) at 30 degrees with the surface's guidance: its parameterization folds
        # round 12 singularities, and one isoline comes back into the port it left. That is no
        # separatrix: the graph has no loop (the matching refused such a graph as bad input, exit 2).
        # Which isolines loop depends on the folded map's rounding (the CLI runs one BLAS thread).
        mesh = SHARED / "sharp_sphere.off"
        if not mesh.exists():
            self.skipTest("../shared/meshes not present")
        with tempfile.TemporaryDirectory() as tmp:
            stats, graph = Path(tmp) / "stats.json", Path(tmp) / "graph.json"
            result = run("layout", mesh, "--sharp-angle", "30", "--field-guidance", "surface", "--stop-after", "graph",
                         "--stats", stats, "--graph-out", graph)
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertGreaterEqual(json.loads(stats.read_text())["graph"]["loop_separatrices"], 1)
            edges = json.loads(graph.read_text())["edges"]
            self.assertTrue(edges)
            self.assertFalse([e for e in edges if e["ports"][0] == e["ports"][1]])
            result = run("solve", graph, "--time-limit", "2")
            self.assertIn(result.returncode, (0, 1), result.stderr)

    def test_solve_graph_dump(self):
        graph = {"format": "quadmatch-graph-1",
                 "ports": [{"virtual": False}] * 4 + [{"virtual": True}],
                 "edges": [{"ports": [0, 1], "l_base": 1, "l_height": 1}, {"ports": [2, 3], "l_base": 1, "l_height": 0},
                           {"ports": [0, 2], "l_base": 0.5, "l_height": 0}, {"ports": [1, 3], "l_base": 0.5, "l_height": 0},
                           {"ports": [3, 4], "l_base": 9, "l_height": 0}],
                 "conflicts": [[2, 3]]}
        with tempfile.TemporaryDirectory() as tmp:
            path, stats = Path(tmp) / "g.json", Path(tmp) / "s.json"
            path.write_text(json.dumps(graph))
            result = run("solve", path, "--alpha", "5", "--stats", stats)
            self.assertEqual(result.returncode, 0, result.stderr)
            matching = json.loads(stats.read_text())["matching"]
            self.assertEqual(matching["status"], "optimal")
            self.assertAlmostEqual(matching["objective"], 7.0)  # (0,1) at 1 + 5 + (2,3) at 1; (0,2)+(1,3) conflict
            graph["conflicts"] = [[0, 1], [2, 3]]
            graph["edges"] = graph["edges"][:4]
            path.write_text(json.dumps(graph))
            result = run("solve", path)
            self.assertEqual(result.returncode, 1)
            self.assertIn("infeasible", result.stdout)
            path.write_text("{not json")
            self.assertBadInput(run("solve", path), "cannot parse graph file")
            graph["edges"][0]["ports"] = [0, 99]
            path.write_text(json.dumps(graph))
            self.assertBadInput(run("solve", path), "graph edge 0")

    @unittest.skipUnless(SHARED.is_dir(), "../shared/meshes not present")
    def test_info_on_every_shared_mesh(self):
        for path in sorted(SHARED.iterdir()):
            if path.suffix not in (".obj", ".off", ".ply", ".stl"):
                continue
            with self.subTest(mesh=path.name):
                result = run("info", path)
                if path.name in KNOWN_DEFECTIVE:
                    self.assertBadInput(result, KNOWN_DEFECTIVE[path.name])
                else:
                    self.assertEqual(result.returncode, 0, result.stderr)


if __name__ == "__main__":
    CLI = os.path.abspath(sys.argv.pop(1))
    unittest.main()
