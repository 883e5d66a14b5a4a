"""QuadMatch against Blender's QuadriFlow remesher, in one headless Blender process (run by
`python3 bench/run.py quadriflow`):
    blender --background --factory-startup --python bench/blender_compare.py -- ZIP OUT.json TIME_LIMIT MESH...
Per mesh: import it, time the QuadMatch operator (result into a new object), then time QuadriFlow
(target 1000 faces) on the same object. Writes a JSON list of rows."""

import json
import sys
import time
from pathlib import Path

import bpy

args = sys.argv[sys.argv.index("--") + 1:]
zip_path, out_path, time_limit, meshes = args[0], Path(args[1]), float(args[2]), [Path(a) for a in args[3:]]
bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
bpy.ops.preferences.addon_enable(module="quadmatch")
import quadmatch.native  # noqa: E402

native = quadmatch.native.load()


def load(path):
    """OBJ through Blender's importer; other formats through QuadMatch's reader (Blender has no OFF)."""
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    if path.suffix == ".obj":
        if hasattr(bpy.ops.wm, "obj_import"):
            bpy.ops.wm.obj_import(filepath=str(path))
        else:
            bpy.ops.import_scene.obj(filepath=str(path))
        obj = bpy.context.selected_objects[0]
    else:
        shape = native.read_mesh(str(path))
        sizes, indices = shape["face_sizes"], shape["face_indices"]
        polygons, k = [], 0
        for n in sizes.tolist():
            polygons.append(indices[k:k + n].tolist())
            k += n
        mesh = bpy.data.meshes.new(path.stem)
        mesh.from_pydata(shape["vertices"].tolist(), [], polygons)
        mesh.update()
        obj = bpy.data.objects.new(path.stem, mesh)
        bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


rows = []
for path in meshes:
    row = {"model": path.name}
    try:
        obj = load(path)
        row["triangles"] = sum(len(p.vertices) - 2 for p in obj.data.polygons)
        start = time.perf_counter()
        result = bpy.ops.mesh.quadmatch_layout(output="NEW_OBJECT", time_limit=time_limit)
        row["quadmatch_s"] = round(time.perf_counter() - start, 3)
        stats = json.loads(bpy.context.scene.quadmatch_last_run.stats_json or "{}")
        layout = stats.get("layout") or {}
        row["patches"], row["valid"] = layout.get("patches"), layout.get("valid")
        row["quadmatch_result"] = sorted(result)
    except RuntimeError as exc:
        row["quadmatch_error"] = str(exc).splitlines()[0][:200]
    try:
        obj = bpy.data.objects[path.stem] if path.stem in bpy.data.objects else bpy.context.view_layer.objects.active
        bpy.ops.object.select_all(action="DESELECT")
        bpy.context.view_layer.objects.active = obj
        obj.select_set(True)
        start = time.perf_counter()
        result = bpy.ops.object.quadriflow_remesh(target_faces=1000, use_mesh_symmetry=False)
        row["quadriflow_s"] = round(time.perf_counter() - start, 3)
        row["quadriflow_faces"] = len(bpy.context.view_layer.objects.active.data.polygons)
        row["quadriflow_result"] = sorted(result)
    except RuntimeError as exc:
        row["quadriflow_error"] = str(exc).splitlines()[0][:200]
    print(json.dumps(row), flush=True)
    rows.append(row)
out_path.write_text(json.dumps(rows, indent=1))
