"""Add-on tests inside headless Blender (run through run_in_blender.py by CTest).
Arguments after '--': the add-on zip, then optionally the shared meshes folder."""

import math
import sys
import unittest
from pathlib import Path

import bmesh
import bpy
from mathutils import Vector

ARGS = sys.argv[sys.argv.index("--") + 1:]
ZIP = Path(ARGS[0])
SHARED = Path(ARGS[1]) if len(ARGS) > 1 else None


def fresh_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def make_active(obj):
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)


def object_from_off(path, name):
    """An OFF file as a new active mesh object."""
    lines = [line.split() for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]
    nv, nf = int(lines[1][0]), int(lines[1][1])
    vertices = [tuple(map(float, line[:3])) for line in lines[2:2 + nv]]
    faces = [tuple(map(int, line[1:1 + int(line[0])])) for line in lines[2 + nv:2 + nv + nf]]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(vertices, [], faces)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.collection.objects.link(obj)
    make_active(obj)
    return obj


def fingerprint(obj):
    from quadmatch.mesh_io import mesh_fingerprint

    return mesh_fingerprint(obj.data)


def run_operator(**options):
    return bpy.ops.mesh.quadmatch_layout(**options)


def apply_modifier(obj, kind, **settings):
    """A modifier of this kind with these settings, applied to obj (returned)."""
    modifier = obj.modifiers.new(kind, kind)
    for key, value in settings.items():
        setattr(modifier, key, value)
    make_active(obj)
    bpy.ops.object.modifier_apply(modifier=modifier.name)
    return obj


def apply_boolean(obj, cutter, operation):
    """obj with a Boolean of the cutter object applied (Blender's default solver, Exact); the cutter goes."""
    apply_modifier(obj, "BOOLEAN", object=cutter, operation=operation)
    bpy.data.objects.remove(cutter)
    make_active(obj)
    return obj


def subdivided_cube(cuts=3, sharp=True):
    """Default cube, subdivided; its 12 edges (as 4 edges each) marked sharp."""
    bpy.ops.mesh.primitive_cube_add()
    obj = bpy.context.active_object
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.mesh.subdivide(number_cuts=cuts)
    bpy.ops.mesh.select_all(action="DESELECT")
    bpy.ops.object.mode_set(mode="OBJECT")
    for edge in obj.data.edges:
        edge.use_edge_sharp = sharp and on_cube_edge(edge_midpoint(obj.data, edge))
    return obj


def edge_midpoint(mesh, edge):
    return (mesh.vertices[edge.vertices[0]].co + mesh.vertices[edge.vertices[1]].co) / 2


def on_cube_edge(point, tol=1e-5):
    return sum(abs(abs(c) - 1) < tol for c in point) >= 2


def patch_ids(mesh):
    patches = [0] * len(mesh.polygons)
    mesh.attributes["quad_patch"].data.foreach_get("value", patches)
    return patches


def assert_uvs_valid(test, mesh, name="QuadLayout"):
    uvs = [0.0] * (2 * len(mesh.loops))
    mesh.uv_layers[name].data.foreach_get("uv", uvs)
    test.assertTrue(all(-1e-6 <= u <= 1 + 1e-6 for u in uvs))
    for poly in mesh.polygons:  # not flipped: every corner turns left (triangles, and the quads kept whole)
        corners = [mesh.uv_layers[name].data[i].uv for i in poly.loop_indices]
        for k in range(len(corners)):
            a, b, c = corners[k - 1], corners[k], corners[(k + 1) % len(corners)]
            test.assertGreater((b - a).cross(c - b), 0)


class AddonTests(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        bpy.ops.preferences.addon_install(filepath=str(ZIP), overwrite=True)
        bpy.ops.preferences.addon_enable(module="quadmatch")

    def setUp(self):
        fresh_scene()
        import addon_utils

        if not addon_utils.check("quadmatch")[1]:
            bpy.ops.preferences.addon_enable(module="quadmatch")
        from quadmatch import ops_generate

        ops_generate._session_cache["key"] = None  # each test starts without a kept graph

    def last_stats(self):
        import json

        return json.loads(bpy.context.scene.quadmatch_last_run.stats_json)

    def test_uv_sphere_into_a_new_object_leaves_the_original_unchanged(self):
        bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)
        obj = bpy.context.active_object
        before = fingerprint(obj)
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["field"]["index_sum4"], 8)
        self.assertEqual(fingerprint(obj), before)
        layout = bpy.data.objects.get(obj.name + "_QuadLayout")
        self.assertIsNotNone(layout)
        self.assertEqual(len(set(patch_ids(layout.data))), stats["layout"]["patches"])

    def test_torus_quads_give_one_patch_with_a_forced_vertex(self):
        # Blender's torus is pure quad without irregular vertex: one regular vertex gets 4 ports; its
        # isolines close exactly along edge loops, cutting the torus into one 4-corner disk.
        bpy.ops.mesh.primitive_torus_add()
        obj = bpy.context.active_object
        self.assertEqual(run_operator(), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["field"]["index_sum4"], 0)
        self.assertGreaterEqual(stats["parameterization"]["forced_vertex"], 0)
        self.assertTrue(stats["layout"]["valid"])
        self.assertEqual(stats["layout"]["patches"], 1)
        self.assertEqual(stats["layout"]["corners"], 4)
        assert_uvs_valid(self, obj.data)

    def test_triangulated_torus_gives_one_patch(self):
        # Without its quads the torus's parameterization is solved: one regular vertex gets 4 ports, and
        # its isolines close because two periods are held on the axes (before, they wound on until the
        # spiral stop and the add-on reported "no layout").
        bpy.ops.mesh.primitive_torus_add()
        obj = bpy.context.active_object
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        bpy.ops.mesh.quads_convert_to_tris()
        bpy.ops.object.mode_set(mode="OBJECT")
        self.assertEqual(run_operator(), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["field"]["index_sum4"], 0)
        self.assertEqual(stats["parameterization"]["aligned_periods"], 2)
        self.assertTrue(stats["layout"]["valid"], stats["layout"].get("invalid_because"))
        self.assertEqual(stats["layout"]["patches"], 1)
        self.assertEqual(stats["layout"]["uv_flipped"], 0)
        self.assertEqual({d.value for d in obj.data.attributes["quad_patch"].data}, {0})

    def test_cube_with_marked_sharp_edges(self):
        obj = subdivided_cube()
        self.assertEqual(sum(e.use_edge_sharp for e in obj.data.edges), 12 * 4)
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        field = self.last_stats()["field"]
        self.assertEqual(field["count"], 8)
        self.assertTrue(all(s["valence"] == 3 for s in field["singularities"]))
        self.assertEqual(field["sharp_edges"], 48)
        # A new object: split mesh, 6 patches, seams exactly on the 12 cube edges.
        layout = bpy.data.objects.get(obj.name + "_QuadLayout")
        self.assertIsNotNone(layout)
        mesh = layout.data
        self.assertEqual(len(set(patch_ids(mesh))), 6)
        self.assertIn("QuadLayout", mesh.uv_layers)
        seams = [e for e in mesh.edges if e.use_seam]
        for edge in seams:
            self.assertTrue(on_cube_edge(edge_midpoint(mesh, edge)))
        self.assertEqual(len(seams), 12 * 4)
        assert_uvs_valid(self, mesh)
        self.assertFalse(self.last_stats()["reused_graph"])
        # Running again with another alpha re-solves on the kept graph and replaces the result object.
        make_active(obj)
        self.assertEqual(run_operator(alpha=1.0, output="NEW_OBJECT"), {"FINISHED"})
        self.assertTrue(self.last_stats()["reused_graph"])
        self.assertEqual(sum(o.name.startswith(obj.name + "_QuadLayout") for o in bpy.data.objects), 1)

    def test_summary_shows_the_intake_warnings(self):
        # A loose vertex is dropped from the layout: the last run's summary says so.
        bpy.ops.mesh.primitive_cube_add()
        obj = bpy.context.active_object
        obj.data.vertices.add(1)
        obj.data.vertices[-1].co = (3.0, 3.0, 3.0)
        obj.data.update()
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        self.assertEqual(self.last_stats()["input"]["warnings"], ["dropped 1 unused vertices"])
        self.assertIn("Warning: dropped 1 unused vertices", bpy.context.scene.quadmatch_last_run.summary)
        self.assertEqual(len(obj.data.vertices), 9)  # the original keeps it

    def test_loose_edges_constrain_nothing(self):
        # A loose edge marked sharp, and one that, having no face, bordered no two materials: before,
        # the material check counted it as a boundary, and the run failed with "sharp edge 9 (8, 9)
        # refers to a vertex that no face uses".
        bpy.ops.mesh.primitive_cube_add()
        obj = bpy.context.active_object
        mesh = obj.data
        mesh.vertices.add(4)
        for k, co in enumerate(((3, 3, 3), (4, 3, 3), (3, 4, 3), (3, 4, 4))):
            mesh.vertices[8 + k].co = co
        mesh.edges.add(2)
        mesh.edges[-2].vertices = (8, 9)
        mesh.edges[-1].vertices = (10, 11)
        mesh.edges[-2].use_edge_sharp = True
        mesh.update()
        before = fingerprint(obj)
        self.assertEqual(run_operator(output="NEW_OBJECT", use_material_boundaries=True), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["input"]["warnings"], ["dropped 4 unused vertices"])
        self.assertEqual(stats["field"]["sharp_edges"], 0)
        self.assertTrue(stats["layout"]["valid"])
        self.assertEqual(fingerprint(obj), before)

    def test_open_cylinder_is_one_patch(self):
        # Blender's cylinder without caps is one row of quads between two rims, with no inner vertex
        # and no singularity: a rim vertex is forced, and its isoline across cuts the band into one
        # 4-corner patch (before: "no layout: the matching found no solution").
        for use_quads in (True, False):
            with self.subTest(use_quad_structure=use_quads):
                for other in list(bpy.data.objects):
                    bpy.data.objects.remove(other)
                bpy.ops.mesh.primitive_cylinder_add(vertices=12, end_fill_type="NOTHING")
                obj = bpy.context.active_object
                self.assertEqual(run_operator(use_quad_structure=use_quads), {"FINISHED"})
                layout = self.last_stats()["layout"]
                self.assertTrue(layout["valid"], layout.get("invalid_because"))
                self.assertEqual(layout["patches"], 1)
                self.assertEqual(layout["corners"], 4)
                assert_uvs_valid(self, obj.data)

    def test_layout_without_corner_angles_is_summarized(self):
        # A right triangle poked near its right angle (float coordinates as Blender keeps them): its
        # one patch is folded, its corners have no angle in uv, and the RSD is null in the stats. The
        # summary failed on it ("unsupported format string passed to NoneType.__format__", a Python
        # error instead of the result).
        from quadmatch.ops_generate import _summary

        mesh = bpy.data.meshes.new("poked")
        c = 0.11999999731779099  # (a float: the file poked_right_triangle.obj has the same point)
        mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 0, -1), (c, 0, -c)], [], [(0, 1, 3), (1, 2, 3), (2, 0, 3)])
        obj = bpy.data.objects.new("poked", mesh)
        bpy.context.collection.objects.link(obj)
        make_active(obj)
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        layout = self.last_stats()["layout"]
        self.assertFalse(layout["valid"])
        self.assertIsNone(layout["rsd_angles_percent"])
        self.assertIn("RSD n/a%", bpy.context.scene.quadmatch_last_run.summary)
        stats = {"input": {"faces": 3, "face_type": "tri", "genus": 0},
                 "layout": {"patches": 1, "valid": False, "rsd_angles_percent": None,
                            "uv_angle_distortion": {"mean": None}, "uv_area_distortion": {"mean": 1.0},
                            "uv_sized_angle_distortion": {"mean": None}, "uv_sized_area_distortion": {"mean": 1.0}},
                 "timings_s": {"total": None}}
        self.assertIn("UV distortion (mean, 1 = none): angle n/a, area 1.00", _summary(stats))

    def test_primitives_get_valid_layouts_with_their_edges_sharp_by_angle(self):
        # Add > Mesh's primitives at an auto-sharp angle of 30 degrees, with and without their quads.
        # Before stop 39 the open cylinder, the 8-sided open cone and the ico sphere had no valid layout.
        primitives = [("cube", {}), ("uv_sphere", {"segments": 16, "ring_count": 8}), ("ico_sphere", {"subdivisions": 1}),
                      ("ico_sphere", {"subdivisions": 3}), ("cylinder", {"end_fill_type": "NGON"}),
                      ("cylinder", {"end_fill_type": "TRIFAN"}), ("cylinder", {"end_fill_type": "NOTHING"}),
                      ("cone", {"vertices": 8, "end_fill_type": "NOTHING"}), ("cone", {"vertices": 8, "end_fill_type": "TRIFAN"}),
                      ("cone", {"end_fill_type": "NGON"}), ("cone", {"vertices": 4}),
                      ("torus", {}), ("grid", {}), ("circle", {"fill_type": "NGON"})]
        for name, options in primitives:
            for use_quads in (True, False):
                with self.subTest(primitive=name, options=options, use_quad_structure=use_quads):
                    for other in list(bpy.data.objects):
                        bpy.data.objects.remove(other)
                    getattr(bpy.ops.mesh, f"primitive_{name}_add")(**options)
                    self.assertEqual(run_operator(sharp_angle=30.0, use_quad_structure=use_quads), {"FINISHED"})
                    layout = self.last_stats()["layout"]
                    self.assertTrue(layout["valid"], layout.get("invalid_because"))
                    self.assertEqual(layout["uv_flipped"], 0)

    def test_hard_surface_constructions_get_valid_layouts(self):
        # What hard-surface modelling leaves (stop 40's sweep): Booleans' concave n-gons, coincident
        # vertices and slivers, bevels over them, a solidified plate with a hole. Laid out at 0 and 30
        # degrees, after the repair where the intake asks for it (as its error offers).
        def cube():
            bpy.ops.mesh.primitive_cube_add()
            return bpy.context.active_object

        def cylinder(**options):
            bpy.ops.mesh.primitive_cylinder_add(**options)
            return bpy.context.active_object

        def cross_drilled():
            obj = cube()
            for rotation in ((0, 0, 0), (math.pi / 2, 0, 0), (0, math.pi / 2, 0)):
                obj = apply_boolean(obj, cylinder(vertices=24, radius=0.4, depth=3, rotation=rotation), "DIFFERENCE")
            return obj

        def pipe_tee():
            return apply_boolean(cylinder(vertices=24, radius=0.5, depth=4),
                           cylinder(vertices=24, radius=0.4, depth=2, location=(0, 1, 0), rotation=(math.pi / 2, 0, 0)),
                           "UNION")

        def tube():
            return apply_boolean(cylinder(vertices=32, radius=1, depth=2), cylinder(vertices=32, radius=0.6, depth=3),
                           "DIFFERENCE")

        def bevelled_hole():
            obj = apply_boolean(cube(), cylinder(vertices=32, radius=0.5, depth=3), "DIFFERENCE")
            return apply_modifier(obj, "BEVEL", width=0.05, segments=2, limit_method="ANGLE")

        def plate():
            bpy.ops.mesh.primitive_plane_add(size=2)
            obj = apply_boolean(bpy.context.active_object, cylinder(vertices=24, radius=0.4, depth=1), "DIFFERENCE")
            return apply_modifier(obj, "SOLIDIFY", thickness=0.2)

        def torus_cut():
            bpy.ops.mesh.primitive_torus_add()
            torus = bpy.context.active_object
            bpy.ops.mesh.primitive_cube_add(location=(1, 0, 0))
            return apply_boolean(torus, bpy.context.active_object, "DIFFERENCE")

        for make in (cross_drilled, pipe_tee, tube, bevelled_hole, plate, torus_cut):
            for angle in (0.0, 30.0):
                with self.subTest(construction=make.__name__, sharp_angle=angle):
                    for other in list(bpy.data.objects):
                        bpy.data.objects.remove(other)
                    make_active(make())
                    try:
                        result = run_operator(sharp_angle=angle)
                    except RuntimeError as exc:
                        self.assertIn("Repair Mesh for Layout", str(exc))
                        self.assertEqual(bpy.ops.mesh.quadmatch_repair(), {"FINISHED"})
                        result = run_operator(sharp_angle=angle)
                    self.assertEqual(result, {"FINISHED"})
                    layout = self.last_stats()["layout"]
                    self.assertTrue(layout["valid"], layout.get("invalid_because"))
                    self.assertEqual(layout["uv_flipped"], 0)

    def test_summary_names_the_sharp_edges_left_out_as_noise(self):
        from quadmatch.ops_generate import _summary

        stats = {"input": {"faces": 4272, "face_type": "tri", "genus": 3},
                 "field": {"count": 104, "index_sum4": -16, "feature_edges": 651, "sharp_noise_edges": 77}}
        self.assertIn("Feature edges: 651 (77 more above the auto-sharp angle left out", _summary(stats))
        stats["field"]["sharp_noise_edges"] = 0
        self.assertIn("Feature edges: 651\n", _summary(stats) + "\n")
        self.assertNotIn("left out", _summary(stats))

    def test_summary_warns_of_a_failed_check_inside_the_solver(self):
        # A check inside COIN-OR that fails no longer ends Blender: the matching goes on without the
        # solver, and the summary says so (the stats as the module gives them, tests/python has the run).
        from quadmatch.ops_generate import _summary

        message = ("a check inside the integer-program solver (COIN-OR) failed (ClpPrimalColumnSteepest.cpp:729: x); "
                   "the best conflict-free matching found without it is returned")
        stats = {"input": {"faces": 4, "face_type": "tri", "genus": 0},
                 "matching": {"status": "time_limit", "chosen_edges": 6, "message": message,
                              "failed_library_check": "ClpPrimalColumnSteepest.cpp:729: x"}}
        self.assertIn(f"Warning: {message} (not proven optimal; please report it with the mesh)", _summary(stats))
        stats["matching"]["failed_library_check"] = ""
        self.assertNotIn("Warning:", _summary(stats))

    def test_summary_notes_jagged_rims(self):
        # A strip whose top rim is a comb of one-cell teeth (tests/data/comb_rim.obj, built here): the
        # summary names its jagged rim and suggests Fill Holes; the layout is made all the same.
        width, height = 12, 3
        vertices = [(i, j, 0.0) for j in range(height + 2) for i in range(width + 1)]
        faces = []
        for j in range(height + 1):
            for i in range(width):
                if j == height and i % 2 == 1:
                    continue  # a gap between two teeth
                a, b = j * (width + 1) + i, j * (width + 1) + i + 1
                faces.append((a, b, b + width + 1, a + width + 1))
        mesh = bpy.data.meshes.new("comb")
        mesh.from_pydata(vertices, [], faces)
        mesh.update()
        obj = bpy.data.objects.new("comb", mesh)
        bpy.context.collection.objects.link(obj)
        make_active(obj)
        self.assertEqual(run_operator(output="NEW_OBJECT", use_quad_structure=False), {"FINISHED"})
        rims = self.last_stats()["field"]["jagged_rims"]
        self.assertEqual((rims["loops"], rims["corners"], rims["step_pairs"]), (1, 26, 11))
        summary = bpy.context.scene.quadmatch_last_run.summary
        self.assertIn("Note: 1 boundary loops have jagged rims", summary)
        self.assertIn("Fill Holes", summary)
        bpy.ops.mesh.primitive_plane_add(size=2)  # a plain square: no such note
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.subdivide(number_cuts=3)
        bpy.ops.object.mode_set(mode="OBJECT")
        self.assertEqual(run_operator(output="NEW_OBJECT", use_quad_structure=False), {"FINISHED"})
        self.assertNotIn("jagged", bpy.context.scene.quadmatch_last_run.summary)

    def test_close_singularity_pairs_can_be_cancelled(self):
        # A bumpy ico sphere (deterministic bumps): with the pair radius the field has no more
        # singularities than without, the same index sum, and the summary counts the pairs.
        from quadmatch.ops_generate import _summary

        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=3)
        obj = bpy.context.active_object
        for i, v in enumerate(obj.data.vertices):
            v.co *= 1.0 + 0.12 * math.sin(7.0 * i)  # measured: 12 singularities, 8 with the pairs cancelled
        counts = {}
        for radius in (0.0, 0.1):
            self.assertEqual(run_operator(output="NEW_OBJECT", dipole_radius=radius), {"FINISHED"})
            stats = self.last_stats()
            self.assertEqual(stats["field"]["index_sum4"], 8)
            counts[radius] = stats["field"]["count"]
            pairs = stats["field"]["cancelled_dipoles"] + stats["field"]["smoothed_copy_cancelled_dipoles"]
            self.assertEqual(pairs > 0, "close pairs cancelled" in _summary(stats))
            self.assertEqual(pairs > 0, radius > 0)
            make_active(obj)
        kept = {"input": {"faces": 9, "face_type": "tri", "genus": 0},
                "field": {"count": 8, "index_sum4": 8, "feature_edges": 0, "pairs_kept_kept": True}}
        self.assertIn("close pairs kept: cancelling them left no valid layout", _summary(kept))
        self.assertLess(counts[0.1], counts[0.0])
        # On a quad mesh laid out along its quads no field is solved: the summary says the option did nothing.
        subdivided_cube(cuts=2, sharp=False)
        self.assertEqual(run_operator(output="NEW_OBJECT", dipole_radius=0.1), {"FINISHED"})
        self.assertIn("close pairs not cancelled: the field follows the quads", _summary(self.last_stats()))

    def test_summary_says_why_a_layout_is_not_valid(self):
        from quadmatch.ops_generate import _summary

        stats = {"input": {"faces": 6786, "face_type": "tri", "genus": 0},
                 "layout": {"patches": 694, "valid": False, "rsd_angles_percent": 12.0,
                            "invalid_because": "the graph has no perfect matching: 3 singularity ports"}}
        self.assertIn("NOT valid", _summary(stats))
        self.assertIn("Not valid because the graph has no perfect matching: 3 singularity ports", _summary(stats))
        stats["layout"].update(valid=True)
        del stats["layout"]["invalid_because"]
        self.assertNotIn("Not valid because", _summary(stats))
        # A matching stopped near its optimum says how near; squeezed UV faces are named.
        stats["matching"] = {"status": "near_optimal", "chosen_edges": 1210, "local_search_found": False,
                             "message": "within 0.66 % of the optimum (its proven lower bound) after 2 "
                                        "integer-program rounds; the search stopped there"}
        stats["layout"].update(uv_collapsed=2)
        summary = _summary(stats)
        self.assertIn("Matching: near_optimal (within 0.66 % of the optimum (its proven lower bound) after 2 "
                      "integer-program rounds), 1210 separatrices", summary)
        self.assertIn("UV: 2 faces squeezed to nearly nothing", summary)
        stats["input"]["faces"] = 4272
        stats["graph"] = {"edges": 5210, "conflicts": 301000, "spiral_stop_lifted_kept": True, "longer_isolines_kept": True}
        self.assertIn("Graph: 5210 edges, 301000 conflicts (isolines grown to twice Lmax", _summary(stats))

    def test_uv_map_as_given_parameterization(self):
        # The default cube's UVs (a net of six squares, subdivided) are periodic: across every seam the
        # faces' UVs differ by a quarter turn and a shift. Used as the parameterization: 8 cones, 6 patches.
        obj = subdivided_cube()
        uv_name = obj.data.uv_layers.active.name
        self.assertEqual(run_operator(output="NEW_OBJECT", parameterization_uv=uv_name), {"FINISHED"})
        stats = self.last_stats()
        self.assertTrue(stats["parameterization"]["given"])
        self.assertLess(stats["parameterization"]["given_deviation"], 1e-5)
        self.assertEqual(stats["field"]["count"], 8)
        layout = bpy.data.objects.get(obj.name + "_QuadLayout")
        self.assertEqual(len(set(patch_ids(layout.data))), 6)
        # One face's UVs turned by 30 degrees: refused with the specific message, nothing written.
        make_active(obj)
        loops = obj.data.polygons[0].loop_indices
        data = obj.data.uv_layers[uv_name].data
        centre = data[loops[0]].uv.copy()
        for i in loops:
            d = data[i].uv - centre
            data[i].uv = (centre.x + 0.866 * d.x - 0.5 * d.y, centre.y + 0.5 * d.x + 0.866 * d.y)
        before = fingerprint(obj)
        bpy.context.scene.quadmatch_last_run.stats_json = ""
        with self.assertRaisesRegex(RuntimeError, "not a periodic parameterization"):
            run_operator(output="IN_PLACE", parameterization_uv=uv_name)
        self.assertEqual(fingerprint(obj), before)
        with self.assertRaisesRegex(RuntimeError, "no UV map 'nothing'"):
            run_operator(parameterization_uv="nothing")

    def test_torus_uv_map_as_given_parameterization(self):
        # Blender's torus UV map is periodic with its periods on the axes, up to float rounding (1e-8):
        # they are held on them, so that the forced vertex's isolines close into one 4-corner patch
        # (before, they wound on to the spiral stop: "no layout: ... 4 ports cannot all be matched").
        bpy.ops.mesh.primitive_torus_add()
        obj = bpy.context.active_object
        self.assertEqual(run_operator(output="NEW_OBJECT", parameterization_uv=obj.data.uv_layers.active.name,
                                      use_quad_structure=False), {"FINISHED"})
        stats = self.last_stats()
        self.assertTrue(stats["parameterization"]["given"])
        self.assertEqual(stats["parameterization"]["aligned_periods"], 2)
        self.assertLess(stats["parameterization"]["given_deviation"], 1e-6)
        self.assertTrue(stats["layout"]["valid"], stats["layout"].get("invalid_because"))
        self.assertEqual(stats["layout"]["patches"], 1)

    def test_in_place_keeps_materials_uvs_groups_attributes_and_sharp_marks(self):
        obj = subdivided_cube()
        mesh = obj.data
        material = bpy.data.materials.new("Painted")
        mesh.materials.append(material)
        self.assertIn("UVMap", mesh.uv_layers)  # the primitive's own UVs
        group = obj.vertex_groups.new(name="Top")
        group.add([v.index for v in mesh.vertices if v.co.z > 0.99], 1.0, "REPLACE")
        height = mesh.attributes.new("height", "FLOAT", "POINT")
        height.data.foreach_set("value", [v.co.z for v in mesh.vertices])
        original_name, original_faces = mesh.name, len(mesh.polygons)
        self.assertEqual(run_operator(), {"FINISHED"})  # default: in place
        new = obj.data
        self.assertEqual(new.name, original_name)
        # Laid out along its quads: the same quads come back (none split), each in one patch.
        self.assertEqual(len(new.polygons), original_faces)
        self.assertEqual({len(p.vertices) for p in new.polygons}, {4})
        self.assertEqual(len(set(patch_ids(new))), 6)
        assert_uvs_valid(self, new)
        self.assertEqual(new.uv_layers.active.name, "QuadLayout")
        self.assertIn("UVMap", new.uv_layers)
        self.assertEqual(list(new.materials), [material])
        # Positions lie on the cube (the shape is unchanged), and interpolated data follows them.
        values = [0.0] * len(new.vertices)
        new.attributes["height"].data.foreach_get("value", values)
        for v in new.vertices:
            self.assertAlmostEqual(max(abs(c) for c in v.co), 1.0, places=5)
            self.assertAlmostEqual(values[v.index], v.co.z, places=4)
        top = obj.vertex_groups["Top"]
        for v in new.vertices:
            weight = next((g.weight for g in v.groups if g.group == top.index), 0.0)
            if v.co.z > 0.999:
                self.assertAlmostEqual(weight, 1.0, places=5)
            elif v.co.z < 0.5:
                self.assertEqual(weight, 0.0)
        uvs = [0.0] * (2 * len(new.loops))
        new.uv_layers["UVMap"].data.foreach_get("uv", uvs)
        self.assertTrue(all(-1e-6 <= u <= 1 + 1e-6 for u in uvs))
        self.assertGreater(len(set(round(u, 4) for u in uvs)), 10)  # interpolated, not constant
        sharp = [e for e in new.edges if e.use_edge_sharp]
        self.assertTrue(sharp)
        for edge in sharp:
            self.assertTrue(on_cube_edge(edge_midpoint(new, edge)))
        self.assertEqual(sum(e.use_seam for e in new.edges), len(sharp))  # here every boundary is a crease

    def check_constraint_kind(self, kind):
        obj = subdivided_cube(sharp=False)
        mesh = obj.data
        if kind == "seams":
            for edge in mesh.edges:
                edge.use_seam = on_cube_edge(edge_midpoint(mesh, edge))
            options = {"use_seams": True}
        else:
            for side in range(6):
                mesh.materials.append(bpy.data.materials.new(f"side{side}"))
            for poly in mesh.polygons:
                n = poly.normal
                k = max(range(3), key=lambda i: abs(n[i]))
                poly.material_index = 2 * k + (n[k] > 0)
            options = {"use_material_boundaries": True}
        # Triangulated so that the quads do not already give the answer.
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        bpy.ops.mesh.quads_convert_to_tris()
        bpy.ops.object.mode_set(mode="OBJECT")
        self.assertEqual(run_operator(use_sharp=False, **options), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["field"]["sharp_edges"], 48)
        self.assertEqual(stats["layout"]["patches"], 6)
        self.assertEqual(stats["field"]["count"], 8)

    def test_polygons_the_layout_leaves_whole_come_back_whole(self):
        # A UV sphere (quads, triangle fans at the poles) laid out by a cross field: the split mesh
        # keeps every input polygon no layout curve cuts, as it was; only the cut ones are triangles.
        bpy.ops.mesh.primitive_uv_sphere_add()
        obj = bpy.context.active_object
        quads = {frozenset(tuple(round(c, 5) for c in obj.data.vertices[i].co) for i in p.vertices)
                 for p in obj.data.polygons if len(p.vertices) == 4}
        self.assertEqual(run_operator(), {"FINISHED"})
        mesh = obj.data
        assert_uvs_valid(self, mesh)
        kept = [p for p in mesh.polygons if len(p.vertices) == 4]
        self.assertGreater(len(kept), len(quads) // 2)  # most of them: curves cross a few rings only
        self.assertLess(len(kept), len(quads))  # some were cut
        for p in kept:
            self.assertIn(frozenset(tuple(round(c, 5) for c in mesh.vertices[i].co) for i in p.vertices), quads)
        self.assertEqual({len(p.vertices) for p in mesh.polygons}, {3, 4})
        # Patch boundaries are edges of the polygons (seams), never inside one.
        patches = patch_ids(mesh)
        face_of_edge = {}
        for p in mesh.polygons:
            for key in p.edge_keys:
                face_of_edge.setdefault(key, []).append(patches[p.index])
        for edge in mesh.edges:
            sides = face_of_edge[edge.key]
            self.assertEqual(edge.use_seam, len(set(sides)) > 1, edge.key)

    def test_custom_normals_auto_smooth_and_properties_are_kept(self):
        # Custom normals all pointing up (as a game asset's baked or weighted normals might be), auto
        # smooth on (3.x), and a custom property on the mesh data: the split mesh has them all.
        bpy.ops.mesh.primitive_uv_sphere_add()
        obj = bpy.context.active_object
        mesh = obj.data
        if hasattr(mesh, "use_auto_smooth"):
            mesh.use_auto_smooth = True
            mesh.auto_smooth_angle = 0.5
        mesh.normals_split_custom_set([(0.0, 0.0, 1.0)] * len(mesh.loops))
        mesh["asset_id"] = 42
        self.assertTrue(mesh.has_custom_normals)
        self.assertEqual(run_operator(), {"FINISHED"})
        new = obj.data
        self.assertGreater(len(new.polygons), 0)
        self.assertTrue(new.has_custom_normals)
        if hasattr(new, "use_auto_smooth"):
            self.assertTrue(new.use_auto_smooth)
            self.assertAlmostEqual(new.auto_smooth_angle, 0.5, places=5)
        if hasattr(new, "calc_normals_split"):
            new.calc_normals_split()
        for loop in new.loops:
            self.assertGreater(loop.normal.z, 0.999)
        self.assertEqual(new["asset_id"], 42)

    def test_edge_creases_bevel_weights_and_edge_attributes_follow_their_edges(self):
        # The UV sphere's equator creased, and an edge attribute on it: the split edges on the equator
        # carry them (their lengths add up to the equator's), no other edge does.
        bpy.ops.mesh.primitive_uv_sphere_add()
        obj = bpy.context.active_object
        mesh = obj.data

        def on_equator(m, edge):
            return all(abs(m.vertices[i].co.z) < 1e-5 for i in edge.vertices)

        def length(m, edge):
            return (m.vertices[edge.vertices[0]].co - m.vertices[edge.vertices[1]].co).length

        equator = [e.index for e in mesh.edges if on_equator(mesh, e)]
        self.assertEqual(len(equator), 32)
        wear = mesh.attributes.new("wear", "FLOAT", "EDGE")
        values = [0.0] * len(mesh.edges)
        for i in equator:
            values[i] = 0.75
        wear.data.foreach_set("value", values)
        creases = "crease" in bpy.types.MeshEdge.bl_rna.properties  # 3.x; 4.x: the attribute crease_edge
        if creases:
            for i in equator:
                mesh.edges[i].crease = 0.5
        circumference = sum(length(mesh, mesh.edges[i]) for i in equator)
        edges = len(mesh.edges)
        self.assertEqual(run_operator(), {"FINISHED"})
        new = obj.data
        self.assertGreater(len(new.edges), edges)  # split
        got = [0.0] * len(new.edges)
        new.attributes["wear"].data.foreach_get("value", got)
        marked = [e for e in new.edges if got[e.index] > 0]
        self.assertTrue(all(on_equator(new, e) and got[e.index] == 0.75 for e in marked))
        self.assertAlmostEqual(sum(length(new, e) for e in marked), circumference, places=4)
        self.assertEqual(len(marked), sum(on_equator(new, e) for e in new.edges))
        if creases:
            self.assertEqual([e.index for e in new.edges if e.crease > 0], [e.index for e in marked])
            self.assertTrue(all(abs(e.crease - 0.5) < 1e-6 for e in marked))

    def test_shape_keys_follow_the_split_mesh(self):
        # A key that doubles the sphere and one relative to it that lifts it: both are linear in the
        # position, so the interpolated keys must be exactly that on every split vertex.
        bpy.ops.mesh.primitive_uv_sphere_add()
        obj = bpy.context.active_object
        vertices = len(obj.data.vertices)
        obj.shape_key_add(name="Basis")
        double = obj.shape_key_add(name="Double", from_mix=False)
        for point in double.data:
            point.co = point.co * 2.0
        double.value = 0.3
        lift = obj.shape_key_add(name="Lift", from_mix=False)
        for point, doubled in zip(lift.data, double.data):
            point.co = doubled.co + Vector((0.0, 0.0, 1.0))
        lift.relative_key = double
        lift.slider_max = 2.0
        self.assertEqual(run_operator(), {"FINISHED"})  # in place
        keys = obj.data.shape_keys.key_blocks
        self.assertEqual([k.name for k in keys], ["Basis", "Double", "Lift"])
        self.assertGreater(len(obj.data.vertices), vertices)  # split along the layout
        self.assertEqual(keys["Lift"].relative_key.name, "Double")
        self.assertAlmostEqual(keys["Double"].value, 0.3)
        self.assertAlmostEqual(keys["Lift"].slider_max, 2.0)
        for v, basis, doubled, lifted in zip(obj.data.vertices, keys["Basis"].data, keys["Double"].data, keys["Lift"].data):
            self.assertLess((basis.co - v.co).length, 1e-5)
            self.assertLess((doubled.co - 2.0 * v.co).length, 1e-5)
            self.assertLess((lifted.co - 2.0 * v.co - Vector((0.0, 0.0, 1.0))).length, 1e-5)

    def test_the_operators_say_why_they_are_greyed_out(self):
        bpy.ops.mesh.primitive_cube_add()
        bpy.ops.object.mode_set(mode="EDIT")
        try:
            for operator in (bpy.ops.mesh.quadmatch_layout, bpy.ops.mesh.quadmatch_repair):
                self.assertFalse(operator.poll())
                with self.assertRaises(RuntimeError) as ctx:
                    operator()
                self.assertIn("Switch to Object Mode", str(ctx.exception))
        finally:
            bpy.ops.object.mode_set(mode="OBJECT")
        bpy.ops.object.empty_add()
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.mesh.quadmatch_layout()
        self.assertIn("Select a mesh object", str(ctx.exception))

    def test_seams_as_constraints(self):
        self.check_constraint_kind("seams")

    def test_material_boundaries_as_constraints(self):
        self.check_constraint_kind("materials")

    def test_evaluated_mesh_with_modifiers_goes_into_a_new_object(self):
        obj = subdivided_cube(cuts=1)
        modifier = obj.modifiers.new("Subdivide", "SUBSURF")
        modifier.subdivision_type = "SIMPLE"
        modifier.levels = 1
        before = fingerprint(obj)
        self.assertEqual(run_operator(use_modifiers=True), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["input"]["faces"], 6 * 16)  # 6 x (2x2) faces, subdivided once more
        self.assertEqual(fingerprint(obj), before)
        self.assertIsNotNone(bpy.data.objects.get(obj.name + "_QuadLayout"))
        self.assertNotIn("QuadMatchEvaluated", bpy.data.meshes)

    def test_boolean_hole_with_its_ngons(self):
        # A cube with a Boolean modifier cutting a cylinder's hole through it, laid out from the
        # evaluated mesh: the faces round the hole are concave n-gons, which the intake refused
        # ("non-manifold edge between vertices 1 and 5") while it cut every polygon as a fan.
        bpy.ops.mesh.primitive_cube_add()
        obj = bpy.context.active_object
        bpy.ops.mesh.primitive_cylinder_add(vertices=32, radius=0.5, depth=3)
        cutter = bpy.context.active_object
        cutter.hide_set(True)
        modifier = obj.modifiers.new("Hole", "BOOLEAN")
        modifier.object = cutter
        modifier.operation = "DIFFERENCE"
        for other in bpy.context.selected_objects:
            other.select_set(False)
        make_active(obj)
        before = fingerprint(obj)
        self.assertEqual(run_operator(use_modifiers=True, sharp_angle=30.0), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["input"]["genus"], 1)
        self.assertGreater(stats["input"]["triangles"], stats["input"]["faces"] + 40)  # n-gons in it
        self.assertTrue(stats["layout"]["valid"], stats["layout"].get("invalid_because"))
        self.assertEqual(fingerprint(obj), before)
        assert_uvs_valid(self, bpy.data.objects[obj.name + "_QuadLayout"].data)

    def test_pure_quad_mesh_uses_its_quads(self):
        obj = subdivided_cube(cuts=3, sharp=False)
        self.assertEqual(run_operator(), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["input"]["face_type"], "quad")
        self.assertTrue(stats["quad"]["used"])
        self.assertEqual(stats["quad"]["base_complex_patches"], 6)
        self.assertEqual(stats["layout"]["patches"], 6)
        self.assertTrue(stats["layout"]["valid"])

    def test_voxel_remesh_quads_are_left_to_the_cross_field(self):
        # Suzanne voxel-remeshed: quads with about half their vertices irregular, whose own layout had
        # 5500 patches for 6274 quads; the cross field lays it out (53), and the summary says why.
        from quadmatch.ops_generate import _summary

        bpy.ops.mesh.primitive_monkey_add()
        obj = bpy.context.active_object
        apply_modifier(obj, "SUBSURF", levels=2)
        obj.data.remesh_voxel_size = 0.05
        bpy.ops.object.voxel_remesh()
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["input"]["face_type"], "quad")
        self.assertFalse(stats["quad"]["used"])
        self.assertIn("of its vertices are irregular", stats["quad"]["not_followed_because"])
        self.assertTrue(stats["layout"]["valid"], stats["layout"].get("invalid_because"))
        self.assertLess(stats["layout"]["patches"], stats["quad"]["quads"] / 20)
        self.assertIn("Quads not followed:", _summary(stats))

    def test_quads_can_be_left_to_the_cross_field(self):
        # A subdivided cylinder: its caps' 32-valent poles make the quads' layout fine (every port of a
        # pole starts a separatrix); without the quads the cross field gives the cylinder's few patches.
        bpy.ops.mesh.primitive_cylinder_add()
        obj = bpy.context.active_object
        modifier = obj.modifiers.new("subdivision", "SUBSURF")
        modifier.levels = 2
        bpy.ops.object.modifier_apply(modifier=modifier.name)
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        with_quads = self.last_stats()
        self.assertTrue(with_quads["quad"]["used"])
        self.assertIn("Follows the quads", bpy.context.scene.quadmatch_last_run.summary)
        self.assertIn("UV distortion (mean, 1 = none): angle ", bpy.context.scene.quadmatch_last_run.summary)
        self.assertEqual(run_operator(output="NEW_OBJECT", use_quad_structure=False), {"FINISHED"})
        without = self.last_stats()
        self.assertFalse(without.get("quad", {}).get("used", False))
        self.assertTrue(without["layout"]["valid"], without["layout"].get("invalid_because"))
        self.assertLess(4 * without["layout"]["patches"], with_quads["layout"]["patches"])
        # The poles' wedges are slivers: the quads' layout has by far the worse UVs (6.8 against 1.7).
        self.assertLess(2 * without["layout"]["uv_angle_distortion"]["mean"],
                        with_quads["layout"]["uv_angle_distortion"]["mean"])
        self.assertNotIn("Follows the quads", bpy.context.scene.quadmatch_last_run.summary)

    def test_unevenly_scaled_object_is_laid_out_as_it_looks(self):
        # Scale (3, 1, 1) left on the object: the layout is the one of the ellipsoid the user sees, the
        # same as with the scale applied, and the split mesh stays in the object's own coordinates.
        import numpy as np

        def world_vertices(obj):
            matrix = np.array(obj.matrix_world)
            local = np.array([v.co for v in obj.data.vertices])
            return local @ matrix[:3, :3].T + matrix[:3, 3]

        bpy.ops.mesh.primitive_uv_sphere_add()
        scaled = bpy.context.active_object
        scaled.scale = (3.0, 1.0, 1.0)
        before = fingerprint(scaled)
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        stats_scaled = self.last_stats()
        layout_scaled = bpy.data.objects[scaled.name + "_QuadLayout"]
        self.assertEqual(fingerprint(scaled), before)
        # The same mesh data (a new primitive may list its faces in another order, and a symmetric
        # shape's equally good layouts are then chosen differently), with the scale applied.
        applied = bpy.data.objects.new("Applied", scaled.data.copy())
        bpy.context.collection.objects.link(applied)
        applied.scale = (3.0, 1.0, 1.0)
        for obj in bpy.context.view_layer.objects:
            obj.select_set(obj == applied)
        bpy.context.view_layer.objects.active = applied
        bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        stats_applied = self.last_stats()
        layout_applied = bpy.data.objects[applied.name + "_QuadLayout"]
        self.assertTrue(stats_scaled["layout"]["valid"])
        self.assertEqual(stats_scaled["field"]["count"], stats_applied["field"]["count"])
        self.assertEqual(stats_scaled["layout"]["patches"], stats_applied["layout"]["patches"])
        a = world_vertices(layout_scaled)
        b = world_vertices(layout_applied)
        self.assertEqual(a.shape, b.shape)
        nearest = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
        self.assertLess(nearest.max(), 1e-4)
        # The sphere as modelled (scale 1) has another layout: the scale was not ignored.
        bpy.ops.mesh.primitive_uv_sphere_add()
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        self.assertNotEqual(self.last_stats()["layout"]["patches"], stats_scaled["layout"]["patches"])

    def test_quad_mesh_goes_into_an_object_of_its_own(self):
        # The cube with its edges marked sharp, its quads left to the cross field: 6 grids of 14 x 14
        # quads at quad size 4 (a face is 57.7 units), closed, on the cube, seams on its 12 edges; the
        # cube itself is unchanged.
        import numpy as np

        obj = subdivided_cube()
        before = fingerprint(obj)
        self.assertEqual(run_operator(output="NEW_OBJECT", use_quad_structure=False, quad_mesh=True, quad_size=4.0),
                         {"FINISHED"})
        self.assertEqual(fingerprint(obj), before)
        quads = bpy.data.objects[obj.name + "_QuadMesh"]
        mesh = quads.data
        self.assertEqual(len(mesh.polygons), 6 * 14 * 14)
        self.assertTrue(all(len(p.vertices) == 4 for p in mesh.polygons))
        self.assertEqual(len(mesh.vertices) - len(mesh.edges) + len(mesh.polygons), 2)
        bm = bmesh.new()
        bm.from_mesh(mesh)
        self.assertTrue(all(len(e.link_faces) == 2 for e in bm.edges))
        bm.free()
        co = np.array([v.co for v in mesh.vertices])
        self.assertLess(np.abs(np.abs(co).max(axis=1) - 1).max(), 1e-5)  # on the cube's surface
        seams = [e for e in mesh.edges if e.use_seam]
        self.assertEqual(len(seams), 12 * 14)
        self.assertTrue(all(on_cube_edge(edge_midpoint(mesh, e)) for e in seams))
        self.assertEqual(len(set(patch_ids(mesh))), 6)
        assert_uvs_valid(self, mesh)
        stats = self.last_stats()["quad_mesh"]
        self.assertEqual((stats["quads"], stats["irregular_vertices"], stats["flipped_quads"]), (1176, 8, 0))
        self.assertIn("Quad mesh: 1176 quads, 1178 vertices, 8 irregular", bpy.context.scene.quadmatch_last_run.summary)
        # Again with another alpha (the kept graph) and another quad size: the quad mesh is replaced.
        make_active(obj)
        self.assertEqual(run_operator(output="NEW_OBJECT", use_quad_structure=False, alpha=1.0, quad_mesh=True,
                                      quad_size=8.0), {"FINISHED"})
        self.assertTrue(self.last_stats()["reused_graph"])
        self.assertEqual(sum(o.name.startswith(obj.name + "_QuadMesh") for o in bpy.data.objects), 1)
        self.assertEqual(len(bpy.data.objects[obj.name + "_QuadMesh"].data.polygons), 6 * 7 * 7)
        # Laid out along its own quads, the unit is one of them (4 a side): quad size 0.5 halves each.
        make_active(obj)
        self.assertEqual(run_operator(output="NEW_OBJECT", quad_mesh=True, quad_size=0.5), {"FINISHED"})
        self.assertTrue(self.last_stats()["quad"]["used"])
        quads = bpy.data.objects[obj.name + "_QuadMesh"].data
        self.assertEqual(len(quads.polygons), 6 * 8 * 8)
        grid = {tuple(np.round(v.co, 5)) for v in quads.vertices}
        self.assertTrue(all(tuple(np.round(v.co, 5)) in grid for v in obj.data.vertices))  # a refinement of them
        # Without the option none is made.
        make_active(obj)
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        self.assertNotIn("quad_mesh", self.last_stats())

    def test_quad_mesh_takes_the_materials_of_the_faces_it_lies_on(self):
        # A UV sphere's upper half in a second material and smooth: so are the quads on it (those
        # within a ring of the equator aside), in place too: the quad mesh reads the faces before the
        # layout replaces them with the split mesh, whose polygons are others (curves cut the sphere's).
        import numpy as np

        bpy.ops.mesh.primitive_uv_sphere_add()
        obj = bpy.context.active_object
        for name in ("Lower", "Upper"):
            obj.data.materials.append(bpy.data.materials.new(name))
        for poly in obj.data.polygons:
            poly.material_index = int(poly.center.z > 0)
            poly.use_smooth = poly.center.z > 0
        for output in ("NEW_OBJECT", "IN_PLACE"):
            make_active(obj)
            self.assertEqual(run_operator(output=output, quad_mesh=True, quad_size=2.0), {"FINISHED"})
            mesh = bpy.data.objects[obj.name + "_QuadMesh"].data
            self.assertEqual([m.name for m in mesh.materials], ["Lower", "Upper"], output)
            z = np.array([p.center.z for p in mesh.polygons])
            material = np.array([p.material_index for p in mesh.polygons])
            smooth = np.array([p.use_smooth for p in mesh.polygons])
            clear = np.abs(z) > 0.1  # (a quad across the equator takes the face under its centre)
            self.assertGreater(clear.sum(), 0.8 * len(z), output)
            self.assertTrue(np.array_equal(material[clear], (z[clear] > 0).astype(int)), output)
            self.assertTrue(np.array_equal(smooth[clear], z[clear] > 0), output)

    def test_quad_mesh_takes_the_vertex_groups_and_shape_keys(self):
        # A UV sphere with a vertex group weighted (z + 1) / 2 and a shape key that lifts it by 1: on
        # the quad mesh the group's weight is (z + 1) / 2 and the key lifts each vertex by 1 (both are
        # linear, so interpolating them in the flat source triangles is exact).
        import numpy as np

        bpy.ops.mesh.primitive_uv_sphere_add()
        obj = bpy.context.active_object
        group = obj.vertex_groups.new(name="Height")
        for v in obj.data.vertices:
            group.add([v.index], (v.co.z + 1) / 2, "REPLACE")
        obj.shape_key_add(name="Basis", from_mix=False)
        lift = obj.shape_key_add(name="Lift", from_mix=False)
        for point in lift.data:
            point.co.z += 1
        self.assertEqual(run_operator(output="NEW_OBJECT", quad_mesh=True, quad_size=2.0), {"FINISHED"})
        quads = bpy.data.objects[obj.name + "_QuadMesh"]
        mesh = quads.data
        co = np.array([v.co for v in mesh.vertices])
        index = quads.vertex_groups["Height"].index
        weights = np.array([next((g.weight for g in v.groups if g.group == index), 0.0) for v in mesh.vertices])
        self.assertLess(np.abs(weights - (co[:, 2] + 1) / 2).max(), 1e-5)
        self.assertEqual([k.name for k in mesh.shape_keys.key_blocks], ["Basis", "Lift"])
        lifted = np.array([p.co for p in mesh.shape_keys.key_blocks["Lift"].data])
        self.assertLess(np.abs(lifted - co - (0, 0, 1)).max(), 1e-5)

    def test_quad_mesh_of_an_unevenly_scaled_object_lies_on_what_the_user_sees(self):
        # Scale (3, 1, 1) on a UV sphere: the quad mesh is in the object's own coordinates, with its
        # matrix, so that in the world it lies on the ellipsoid (within the sphere's facets).
        import numpy as np

        bpy.ops.mesh.primitive_uv_sphere_add()
        sphere = bpy.context.active_object
        sphere.scale = (3.0, 1.0, 1.0)
        self.assertEqual(run_operator(output="NEW_OBJECT", quad_mesh=True, quad_size=2.0), {"FINISHED"})
        self.assertTrue(self.last_stats()["layout"]["valid"])
        quads = bpy.data.objects[sphere.name + "_QuadMesh"]
        self.assertEqual(tuple(quads.scale), (3.0, 1.0, 1.0))
        local = np.array([v.co for v in quads.data.vertices])
        self.assertGreater(len(local), 100)
        radius = np.linalg.norm(local, axis=1)  # the unit sphere in the object's coordinates
        self.assertLess(np.abs(radius - 1).max(), 0.01)
        self.assertEqual(len(quads.data.vertices) - len(quads.data.edges) + len(quads.data.polygons), 2)

    def test_atlas_uvs_pack_patches_without_overlap(self):
        obj = subdivided_cube()
        self.assertEqual(run_operator(uv_mode="ATLAS"), {"FINISHED"})
        mesh = obj.data
        assert_uvs_valid(self, mesh)
        patches = patch_ids(mesh)
        boxes = {}
        uv = mesh.uv_layers["QuadLayout"].data
        for poly in mesh.polygons:
            box = boxes.setdefault(patches[poly.index], [1e9, 1e9, -1e9, -1e9])
            for i in poly.loop_indices:
                u, v = uv[i].uv
                box[:] = [min(box[0], u), min(box[1], v), max(box[2], u), max(box[3], v)]
        self.assertEqual(len(boxes), 6)
        values = list(boxes.values())
        for i, a in enumerate(values):  # the patches' squares are disjoint (up to a shared edge)
            for b in values[i + 1:]:
                overlap_u = min(a[2], b[2]) - max(a[0], b[0])
                overlap_v = min(a[3], b[3]) - max(a[1], b[1])
                self.assertFalse(overlap_u > 1e-6 and overlap_v > 1e-6)

    def test_sized_uvs_are_integer_rectangles_that_agree_across_patches(self):
        obj = subdivided_cube()
        self.assertEqual(run_operator(uv_mode="SIZED"), {"FINISHED"})
        mesh = obj.data
        patches = patch_ids(mesh)
        uv = mesh.uv_layers["QuadLayout"].data
        extent = {}
        for poly in mesh.polygons:
            box = extent.setdefault(patches[poly.index], [0.0, 0.0])
            for i in poly.loop_indices:
                self.assertGreaterEqual(min(uv[i].uv), -1e-6)
                box[0], box[1] = max(box[0], uv[i].uv[0]), max(box[1], uv[i].uv[1])
        self.assertEqual(len(extent), 6)
        for w, h in extent.values():  # integer sides; on the cube all six squares are the same
            self.assertAlmostEqual(w, round(w), places=5)
            self.assertGreaterEqual(round(w), 1)
            self.assertAlmostEqual(w, h, places=5)
        self.assertEqual(len({round(w) for w, _ in extent.values()}), 1)

    def test_obj_export_keeps_the_per_patch_uvs(self):
        import tempfile

        obj = subdivided_cube()
        self.assertEqual(run_operator(), {"FINISHED"})
        mesh = obj.data
        expected = {(round(d.uv[0], 4), round(d.uv[1], 4)) for d in mesh.uv_layers["QuadLayout"].data}
        with tempfile.TemporaryDirectory() as tmp:
            path = f"{tmp}/layout.obj"
            if hasattr(bpy.ops.wm, "obj_export"):
                bpy.ops.wm.obj_export(filepath=path, export_selected_objects=False, export_uv=True,
                                      export_materials=False)
            else:
                bpy.ops.export_scene.obj(filepath=path, use_uvs=True, use_materials=False)
            with open(path) as f:
                written = {(round(float(line.split()[1]), 4), round(float(line.split()[2]), 4))
                           for line in f if line.startswith("vt ")}
        self.assertTrue(expected)
        self.assertEqual(written, expected)  # the active UV map is QuadLayout

    def test_select_patch_boundaries(self):
        obj = subdivided_cube()
        self.assertEqual(run_operator(), {"FINISHED"})
        self.assertEqual(bpy.ops.mesh.quadmatch_select_boundaries(), {"FINISHED"})
        bpy.ops.object.mode_set(mode="OBJECT")
        mesh = obj.data
        self.assertEqual([e.index for e in mesh.edges if e.select], [e.index for e in mesh.edges if e.use_seam])

    def test_suzanne_triangulated_is_reported_and_unchanged(self):
        import bmesh

        bpy.ops.mesh.primitive_monkey_add()
        obj = bpy.context.active_object
        bm = bmesh.new()
        bm.from_mesh(obj.data)
        bmesh.ops.triangulate(bm, faces=bm.faces[:], quad_method="BEAUTY", ngon_method="BEAUTY")
        bm.to_mesh(obj.data)
        bm.free()
        before = fingerprint(obj)
        with self.assertRaises(RuntimeError) as ctx:
            run_operator()
        # Triangulated Suzanne has two triangles on the same three vertices, a flap folded onto an edge
        # that so has 4 faces; intake names the pair (the root cause) before the non-manifold edge.
        message = str(ctx.exception)
        self.assertIn("are duplicates (same vertices), a flap on edge", message)
        self.assertIn("delete both", message)
        self.assertIn("Repair Mesh for Layout", message)  # the offer
        self.assertEqual(fingerprint(obj), before)
        # Taking the offer: the repair deletes both triangles of the flap (it had kept one and split the
        # edge, which left it a lone triangle: a layout with a patch of no corners) and nothing else.
        faces = len(obj.data.polygons)
        self.assertEqual(bpy.ops.mesh.quadmatch_repair(), {"FINISHED"})
        self.assertEqual(len(obj.data.polygons), faces - 2)
        bpy.context.scene.quadmatch_last_run.stats_json = ""
        self.assertEqual(run_operator(output="NEW_OBJECT", time_limit=20), {"FINISHED"})
        layout = self.last_stats()["layout"]
        self.assertTrue(layout["valid"], layout.get("invalid_because"))
        self.assertEqual(layout["non_quad_patches"], 0)

    def test_boolean_sliver_is_repaired(self):
        # A cube minus a sphere (Boolean, Exact): Blender 3.4 leaves two slivers about 5e-7 across on
        # the 2 m cube, which the intake refuses as of zero area. The repair dissolved degenerate
        # geometry only below 1e-9 ("nothing to fix"); it now goes to a millionth of the size.
        bpy.ops.mesh.primitive_cube_add()
        obj = bpy.context.active_object
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.8, location=(0.6, 0.6, 0.6))
        apply_boolean(obj, bpy.context.active_object, "DIFFERENCE")
        try:
            run_operator()
            refused = None
        except RuntimeError as exc:
            refused = str(exc)
        if bpy.app.version[:2] == (3, 4):
            self.assertIsNotNone(refused, "Blender 3.4's Boolean left no sliver")
        if refused:
            self.assertTrue("zero area" in refused or "side of zero length" in refused, refused)
            self.assertIn("Repair Mesh for Layout", refused)
        faces = len(obj.data.polygons)
        self.assertEqual(bpy.ops.mesh.quadmatch_repair(), {"FINISHED"})
        self.assertLess(len(obj.data.polygons), faces + (0 if refused else 1))
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        layout = self.last_stats()["layout"]
        self.assertTrue(layout["valid"], layout.get("invalid_because"))

    def test_long_sliver_is_repaired(self):
        # A sliver whose corners are far apart: a unit square with a vertex 1e-14 above the middle of
        # its bottom side. The intake refuses the triangle under it as of zero area; the repair
        # dissolves it: its height, not a side, is below the repair's distance (below the old 1e-9
        # too: this pins down that a height is enough, the Boolean test above the new distance).
        mesh = bpy.data.meshes.new("sliver")
        mesh.from_pydata([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0.5, 1e-14, 0)], [],
                         [(0, 4, 3), (4, 1, 2), (4, 2, 3), (0, 1, 4)])
        obj = bpy.data.objects.new("sliver", mesh)
        bpy.context.collection.objects.link(obj)
        make_active(obj)
        with self.assertRaises(RuntimeError) as ctx:
            run_operator()
        self.assertIn("face 3 has zero area", str(ctx.exception))
        self.assertEqual(bpy.ops.mesh.quadmatch_repair(), {"FINISHED"})
        self.assertEqual(len(obj.data.polygons), 3)
        self.assertEqual(run_operator(), {"FINISHED"})
        self.assertTrue(self.last_stats()["layout"]["valid"])

    def test_cancelled_job_leaves_mesh_unchanged(self):
        from quadmatch import mesh_io, native
        from quadmatch.core.job import LayoutJob

        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=4)
        obj = bpy.context.active_object
        before = fingerprint(obj)
        module = native.load()
        job = LayoutJob(module, *mesh_io.read_mesh(obj.data), {})
        job.cancel()
        job.run_here()
        self.assertIsInstance(job.error, module.CancelledError)
        self.assertEqual(fingerprint(obj), before)

    def test_threaded_job_reports_progress(self):
        from quadmatch import mesh_io, native
        from quadmatch.core.job import LayoutJob

        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=5)
        job = LayoutJob(native.load(), *mesh_io.read_mesh(bpy.context.active_object.data), {}).start()
        job._thread.join(60)
        self.assertTrue(job.done)
        self.assertIsNone(job.error)
        stages = []
        while not job.events.empty():
            stages.append(job.events.get_nowait()[0])
        self.assertIn("field", stages)

    @unittest.skipUnless(SHARED and (SHARED / "rockerarm_2500.obj").exists(), "shared meshes not present")
    def test_imported_shared_mesh(self):
        if hasattr(bpy.ops.wm, "obj_import"):
            bpy.ops.wm.obj_import(filepath=str(SHARED / "rockerarm_2500.obj"))
        else:
            bpy.ops.import_scene.obj(filepath=str(SHARED / "rockerarm_2500.obj"))
        obj = bpy.context.selected_objects[0]
        make_active(obj)
        self.assertEqual(run_operator(), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["input"]["genus"], 1)
        self.assertEqual(stats["field"]["index_sum4"], 0)

    @unittest.skipUnless(SHARED and (SHARED / "mech_holes_shark.off").exists(), "shared meshes not present")
    def test_flawed_patches_of_an_invalid_layout_are_marked_and_selectable(self):
        # Mech with its edges over 45 degrees marked sharp: no perfect matching exists, so ports are
        # left open and the layout is not valid; its non-quad patches' faces are marked and
        # selectable. (At an auto-sharp angle of 45 degrees instead, the creases at the folded
        # corners are let go and the layout is valid.)
        obj = object_from_off(SHARED / "mech_holes_shark.off", "mech")
        mesh = obj.data
        self.assertEqual(run_operator(output="NEW_OBJECT", sharp_angle=45.0, time_limit=20), {"FINISHED"})
        stats = self.last_stats()
        self.assertTrue(stats["layout"]["valid"])
        self.assertTrue(stats["field"]["creases_let_go_kept"])
        self.assertIn("let go at corners the layout could not follow", bpy.context.scene.quadmatch_last_run.summary)
        bpy.data.objects.remove(bpy.data.objects["mech" + "_QuadLayout"])
        bm = bmesh.new()
        bm.from_mesh(mesh)
        for edge in bm.edges:
            edge.smooth = not (edge.is_manifold and edge.calc_face_angle() > math.radians(45.0))
        bm.to_mesh(mesh)
        bm.free()
        make_active(obj)
        self.assertEqual(run_operator(output="NEW_OBJECT", time_limit=20, quad_mesh=True), {"FINISHED"})
        stats = self.last_stats()
        self.assertFalse(stats["field"]["creases_let_go_tried"])  # the user's sharp edges stay
        self.assertFalse(stats["layout"]["valid"])
        self.assertGreater(stats["matching"]["ports_left_open"], 0)
        self.assertIn("Not valid because", bpy.context.scene.quadmatch_last_run.summary)
        # No quad mesh of a layout that is not valid, and the summary says why.
        self.assertIn("No quad mesh: the layout is not valid", bpy.context.scene.quadmatch_last_run.summary)
        self.assertNotIn("mech_QuadMesh", bpy.data.objects)
        layout = bpy.data.objects["mech" + "_QuadLayout"]
        self.assertNotIn("quad_patch_flawed", obj.data.attributes)  # the original is unchanged
        flags = [d.value for d in layout.data.attributes["quad_patch_flawed"].data]
        patch = [d.value for d in layout.data.attributes["quad_patch"].data]
        flawed_patches = {p for p, f in zip(patch, flags) if f}
        self.assertEqual(flawed_patches, {b["patch"] for b in stats["layout"]["bad_patches"]} |
                         set(stats["layout"]["uv_flipped_patches"]))
        self.assertTrue(all(f == (p in flawed_patches) for p, f in zip(patch, flags)))  # whole patches
        make_active(layout)
        self.assertEqual(bpy.ops.mesh.quadmatch_select_flawed(), {"FINISHED"})
        bpy.ops.object.mode_set(mode="OBJECT")
        self.assertEqual([poly.select for poly in layout.data.polygons], flags)
        # A valid layout has no such attribute (and the operator is not offered).
        cube = subdivided_cube()
        self.assertEqual(run_operator(), {"FINISHED"})
        self.assertNotIn("quad_patch_flawed", cube.data.attributes)

    @unittest.skipUnless(SHARED and (SHARED / "screwdriver.off").exists(), "shared meshes not present")
    def test_patches_with_flipped_uvs_of_a_valid_layout_are_marked_and_reported(self):
        # Screwdriver at 45 degrees: a valid layout, but one patch beside a fold at a crease's tip has
        # two corners at one uv, and 3 of its UV triangles flip. Its faces are marked flawed, and the
        # summary says where.
        obj = object_from_off(SHARED / "screwdriver.off", "screwdriver")
        self.assertEqual(run_operator(output="NEW_OBJECT", sharp_angle=45.0, time_limit=20), {"FINISHED"})
        stats = self.last_stats()
        self.assertTrue(stats["layout"]["valid"])
        flipped = stats["layout"]["uv_flipped_patches"]
        self.assertGreater(stats["layout"]["uv_flipped"], 0)
        self.assertGreater(len(flipped), 0)
        self.assertIn("triangles flipped, in patch", bpy.context.scene.quadmatch_last_run.summary)
        layout = bpy.data.objects["screwdriver_QuadLayout"]
        flags = [d.value for d in layout.data.attributes["quad_patch_flawed"].data]
        patch = [d.value for d in layout.data.attributes["quad_patch"].data]
        self.assertTrue(all(f == (p in flipped) for p, f in zip(patch, flags)))
        self.assertNotIn("quad_patch_flawed", obj.data.attributes)  # the original is unchanged

    def test_beautify_flat_triangles_of_a_text(self):
        # Text converted to a mesh (Blender's manual shows Beautify Faces on one): each letter's caps
        # are slivers from rim to rim, which give jagged patch boundaries and extra singularities.
        # "Beautify flat triangles" rotates their edges first: "QM" merged by distance, 106 -> 60
        # patches, 50 -> 38 singularities (measured). The shape stays (the same area), the original
        # is unchanged and the beautified copy is gone.
        bpy.ops.object.text_add()
        bpy.context.active_object.data.body = "QM"
        bpy.context.active_object.data.extrude = 0.1
        bpy.ops.object.convert(target="MESH")
        obj = bpy.context.active_object
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        bpy.ops.mesh.remove_doubles()
        bpy.ops.object.mode_set(mode="OBJECT")
        before = fingerprint(obj)
        area = sum(polygon.area for polygon in obj.data.polygons)
        self.assertEqual(run_operator(output="NEW_OBJECT"), {"FINISHED"})
        plain = self.last_stats()
        self.assertEqual(plain["beautified_edges"], 0)
        meshes = set(bpy.data.meshes.keys())
        self.assertEqual(run_operator(output="NEW_OBJECT", beautify_flat=True), {"FINISHED"})
        stats = self.last_stats()
        self.assertGreater(stats["beautified_edges"], 0)
        self.assertIn("Beautified:", bpy.context.scene.quadmatch_last_run.summary)
        self.assertTrue(plain["layout"]["valid"])
        self.assertTrue(stats["layout"]["valid"])
        self.assertEqual(stats["layout"]["uv_flipped"], 0)
        self.assertLess(stats["layout"]["patches"], 0.8 * plain["layout"]["patches"])
        self.assertLess(stats["field"]["count"], plain["field"]["count"])
        self.assertEqual(fingerprint(obj), before)
        layout = bpy.data.objects[obj.name + "_QuadLayout"]
        self.assertAlmostEqual(sum(polygon.area for polygon in layout.data.polygons), area, delta=1e-5 * area)
        self.assertEqual(set(bpy.data.meshes.keys()), meshes)  # (the previous layout's mesh was replaced)
        # In place: the split of the beautified copy replaces the mesh, and the copy is gone too.
        self.assertEqual(run_operator(beautify_flat=True), {"FINISHED"})
        self.assertEqual(self.last_stats()["layout"]["patches"], stats["layout"]["patches"])
        self.assertEqual(len(set(patch_ids(obj.data))), stats["layout"]["patches"])
        self.assertAlmostEqual(sum(polygon.area for polygon in obj.data.polygons), area, delta=1e-5 * area)
        self.assertFalse(any(name.startswith("QuadMatch") for name in bpy.data.meshes.keys()))

    def test_beautify_rotates_only_edges_that_carry_nothing(self):
        # A thin rhombus cut along its long diagonal: two slivers in one plane, whose short diagonal
        # is the better one. A mark, material, smooth flag, attribute or UV that differs across the
        # long one, or a bend (also one only in a shape key), keeps it where it is.
        from quadmatch.beautify import beautify_flat_triangles, flippable_edges

        def rhombus(name):
            mesh = bpy.data.meshes.new(name)
            mesh.from_pydata([(-1, 0, 0), (1, 0, 0), (0, 0.1, 0), (0, -0.1, 0)], [], [(0, 1, 2), (1, 0, 3)])
            return mesh

        def diagonal(mesh):
            return next(edge.index for edge in mesh.edges if set(edge.vertices) == {0, 1})

        plain = rhombus("plain")
        self.assertEqual(list(flippable_edges(plain)), [diagonal(plain)])
        cases = {name: rhombus(name) for name in ("seam", "sharp", "crease", "material", "smooth", "face attribute",
                                                  "edge attribute", "uv", "corner colour", "custom normal", "bent",
                                                  "shape key")}
        cases["seam"].edges[diagonal(cases["seam"])].use_seam = True
        cases["sharp"].edges[diagonal(cases["sharp"])].use_edge_sharp = True
        crease = cases["crease"]
        if "crease" in bpy.types.MeshEdge.bl_rna.properties:  # 3.x (4.x: the attribute)
            crease.edges[diagonal(crease)].crease = 1.0
        else:
            crease.attributes.new("crease_edge", "FLOAT", "EDGE").data[diagonal(crease)].value = 1.0
        cases["material"].polygons[1].material_index = 1
        cases["smooth"].polygons[1].use_smooth = not cases["smooth"].polygons[0].use_smooth
        cases["face attribute"].attributes.new("region", "INT", "FACE").data[1].value = 2
        weighted = cases["edge attribute"]
        weighted.attributes.new("weight", "FLOAT", "EDGE").data[diagonal(weighted)].value = 0.5
        uv = cases["uv"].uv_layers.new(name="UVMap")
        for loop in cases["uv"].loops:  # the vertices' own x, y; the second face's corner at vertex 0 shifted
            uv.data[loop.index].uv = cases["uv"].vertices[loop.vertex_index].co.xy
        uv.data[4].uv.x += 0.5
        colour = cases["corner colour"].attributes.new("tint", "FLOAT_COLOR", "CORNER")
        colour.data[3].color = (1, 0, 0, 1)  # the second face's corner at vertex 1, which the first has white
        custom = cases["custom normal"]
        if hasattr(custom, "use_auto_smooth"):  # 3.x keeps custom normals only with it
            custom.use_auto_smooth = True
        custom.normals_split_custom_set([(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0.6, 0.8), (0, 0, 1), (0, 0, 1)])
        cases["bent"].vertices[3].co.z = 0.01
        shaped = bpy.data.objects.new("shaped", cases["shape key"])
        bpy.context.collection.objects.link(shaped)
        shaped.shape_key_add(name="Basis")
        shaped.shape_key_add(name="Bend").data[3].co.z = 0.01
        cases["duplicate"] = bpy.data.meshes.new("duplicate")  # a triangle and its copy: every edge twice
        cases["duplicate"].from_pydata([(-1, 0, 0), (1, 0, 0), (0, 0.1, 0)], [], [(0, 1, 2), (0, 1, 2)])
        for name, mesh in cases.items():
            with self.subTest(case=name):
                self.assertEqual(len(flippable_edges(mesh)), 0)
        self.assertEqual(beautify_flat_triangles(plain), 1)
        self.assertEqual({frozenset(edge.vertices) for edge in plain.edges},
                         {frozenset(pair) for pair in ((0, 2), (2, 1), (1, 3), (3, 0), (2, 3))})
        self.assertEqual(beautify_flat_triangles(cases["uv"]), 0)

    def test_zz_disable_enable_twice_leaks_nothing(self):
        for _ in range(2):
            bpy.ops.preferences.addon_disable(module="quadmatch")
            self.assertFalse(hasattr(bpy.types, "QUADMATCH_PT_main"))
            self.assertFalse(hasattr(bpy.types.Scene, "quadmatch_last_run"))
            bpy.ops.preferences.addon_enable(module="quadmatch")
            self.assertTrue(hasattr(bpy.types, "QUADMATCH_PT_main"))


if __name__ == "__main__":
    result = unittest.main(argv=["blender"], exit=False, verbosity=2).result
    sys.exit(0 if result.wasSuccessful() else 1)
