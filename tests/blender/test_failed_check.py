"""A failed check inside COIN-OR (Debian builds it with its assertions on) inside Blender: CTest
preloads the probe library (tests/native/assert_probe.cpp) with QUADMATCH_ASSERT_PROBE=cbc, so that
every CBC search fails one. Blender must live on: the operator finishes with a layout, the summary
warns, and the user's mesh is as it was. (Before stop 47 glibc's abort() ended Blender.)
Usage: blender --background --python tests/blender/test_failed_check.py -- dist/quadmatch.zip"""

import sys

import bpy

ZIP = sys.argv[sys.argv.index("--") + 1]


def main():
    bpy.ops.preferences.addon_install(filepath=ZIP, overwrite=True)
    bpy.ops.preferences.addon_enable(module="quadmatch")
    points = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    mesh = bpy.data.meshes.new("tetra")  # tests/data/tetra.obj: its matching needs CBC
    mesh.from_pydata(points, [], [(0, 2, 1), (0, 1, 3), (1, 2, 3), (0, 3, 2)])
    obj = bpy.data.objects.new("tetra", mesh)
    bpy.context.collection.objects.link(obj)
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    result = bpy.ops.mesh.quadmatch_layout(output="NEW_OBJECT")
    summary = bpy.context.scene.quadmatch_last_run.summary
    print(summary, flush=True)
    assert result == {"FINISHED"}, result
    assert "Warning: a check inside the integer-program solver (COIN-OR) failed" in summary, summary
    assert "Patches: " in summary and "(valid)" in summary, summary
    assert [tuple(v.co) for v in obj.data.vertices] == points, "the user's mesh changed"
    print("PASS: Blender lived through a failed check inside CBC", flush=True)


main()
