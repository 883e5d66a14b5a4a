"""Undo in a real Blender window (undo needs one: `bpy.ops.ed.undo()` fails its poll in --background).
Run under Xvfb by CTest:
    xvfb-run -a blender --factory-startup --python tests/blender/test_undo.py -- dist/quadmatch.zip
Driven from bpy.app.timers: prepare the default cube (subdivided, edges marked sharp), invoke the
operator (modal, threaded, as a user's click does, with a quad mesh), wait for it, undo once, and
check that the mesh is exactly the original again and the quad mesh is gone. Exits 0 on success, 1
with a message otherwise."""

import os
import sys
import time
import traceback

import bpy

ZIP = sys.argv[sys.argv.index("--") + 1]
STATE = {"phase": "prepare", "started": time.time(), "before": None}
TIMEOUT_S = 180


def finish(code, message):
    print(("PASS: " if code == 0 else "FAIL: ") + message, flush=True)
    sys.stdout.flush()
    os._exit(code)


def override():
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    return bpy.context.temp_override(window=window, area=area, region=region)


def fingerprint(mesh):
    import numpy as np

    co = np.empty(3 * len(mesh.vertices), dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    return (len(mesh.vertices), len(mesh.edges), len(mesh.polygons), hash(co.tobytes()),
            "quad_patch" in mesh.attributes)


def step():
    try:
        if time.time() - STATE["started"] > TIMEOUT_S:
            finish(1, f"timed out in phase {STATE['phase']}")
        if STATE["phase"] == "prepare":
            import bmesh

            with override():
                bpy.ops.preferences.addon_install(filepath=ZIP, overwrite=True)
                bpy.ops.preferences.addon_enable(module="quadmatch")
                cube = bpy.data.objects["Cube"]
                bpy.context.view_layer.objects.active = cube
                cube.select_set(True)
                bm = bmesh.new()
                bm.from_mesh(cube.data)
                bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=2, use_grid_fill=True)
                bm.to_mesh(cube.data)
                bm.free()
                for edge in cube.data.edges:
                    a, b = (cube.data.vertices[i].co for i in edge.vertices)
                    edge.use_edge_sharp = sum(abs(abs(c) - 1) < 1e-6 for c in (a + b) / 2) >= 2
                bpy.ops.ed.undo_push(message="prepared cube")
                STATE["before"] = fingerprint(cube.data)
                result = bpy.ops.mesh.quadmatch_layout("INVOKE_DEFAULT", quad_mesh=True, quad_size=2.0)
            if result != {"RUNNING_MODAL"}:
                finish(1, f"invoke returned {result}, expected RUNNING_MODAL (a threaded run)")
            STATE["phase"] = "running"
            return 0.2
        if STATE["phase"] == "running":
            mesh = bpy.data.objects["Cube"].data
            if "quad_patch" not in mesh.attributes:
                return 0.2  # the modal operator is still working (Blender stays responsive meanwhile)
            if not bpy.context.scene.quadmatch_last_run.stats_json:
                finish(1, "the mesh changed but no stats were recorded")
            if "Cube_QuadMesh" not in bpy.data.objects:
                finish(1, "no quad mesh object 'Cube_QuadMesh' was made")
            with override():
                bpy.ops.ed.undo()
            STATE["phase"] = "check"
            return 0.2
        if STATE["phase"] == "check":
            after = fingerprint(bpy.data.objects["Cube"].data)
            if after != STATE["before"]:
                finish(1, f"undo did not restore the mesh: {after} != {STATE['before']}")
            if "Cube_QuadMesh" in bpy.data.objects:
                finish(1, "undo left the quad mesh object 'Cube_QuadMesh'")
            finish(0, f"one undo restored the original mesh {after[:3]} and removed the quad mesh")
    except Exception:  # any error fails the test instead of leaving Blender open
        traceback.print_exc()
        finish(1, "exception")
    return None


bpy.app.timers.register(step, first_interval=1.0)
