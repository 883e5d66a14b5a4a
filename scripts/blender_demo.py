"""Headless demo, run by `python3 build_addon.py demo` inside Blender:
    blender --background --factory-startup --python scripts/blender_demo.py -- dist/quadmatch.zip out/demo
Installs the add-on into the (temporary) user dirs, builds the embedded demo mesh (a block with a
hole: genus 1, sharp creases), runs the operator and writes demo.blend, demo.obj, stats.json, demo.png,
and the layout's quad mesh: demo_quads.obj, demo_quads.png."""

import json
import sys
from pathlib import Path

import bpy

zip_path, out_dir = (Path(a) for a in sys.argv[sys.argv.index("--") + 1:][:2])
out_dir.mkdir(parents=True, exist_ok=True)

bpy.ops.preferences.addon_install(filepath=str(zip_path), overwrite=True)
bpy.ops.preferences.addon_enable(module="quadmatch")
import quadmatch.native  # noqa: E402  (after enabling: the package is on sys.path now)

native = quadmatch.native.load()
for obj in list(bpy.data.objects):
    bpy.data.objects.remove(obj)

# The embedded default mesh comes from the native shape generator (no file needed).
shape = native.make_shape("frame", resolution=6)
sizes, indices = shape["face_sizes"], shape["face_indices"]
polygons, k = [], 0
for n in sizes:
    polygons.append(indices[k:k + n].tolist())
    k += n
mesh = bpy.data.meshes.new("QuadMatchDemo")
mesh.from_pydata(shape["vertices"].tolist(), [], polygons)
mesh.update()
sharp = {tuple(sorted(e)) for e in shape["sharp_edges"].tolist()}
for edge in mesh.edges:
    edge.use_edge_sharp = tuple(sorted(edge.vertices)) in sharp
obj = bpy.data.objects.new("QuadMatchDemo", mesh)
bpy.context.scene.collection.objects.link(obj)
bpy.context.view_layer.objects.active = obj
obj.select_set(True)

result = bpy.ops.mesh.quadmatch_layout(output="NEW_OBJECT", quad_mesh=True, quad_size=2.0)
last = bpy.context.scene.quadmatch_last_run
stats = json.loads(last.stats_json) if last.stats_json else {}
(out_dir / "stats.json").write_text(json.dumps(stats, indent=2))

# Singularities as small spheres: red = valence 3, blue = valence 5 and more.
markers = []
for s in stats.get("field", {}).get("singularities", []):
    co = obj.data.vertices[s["vertex"]].co
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.06, location=co, segments=16, ring_count=8)
    marker = bpy.context.active_object
    marker.color = (0.9, 0.1, 0.1, 1) if s["valence"] < 4 else (0.1, 0.3, 0.9, 1)
    markers.append(marker)
obj.color = (0.8, 0.8, 0.75, 1)
layout = bpy.data.objects.get(obj.name + "_QuadLayout")
quads = bpy.data.objects.get(obj.name + "_QuadMesh")
if quads is not None:  # (its own picture below: it lies on the layout)
    quads.hide_render = True
shown = obj
if layout is not None and layout.type == "MESH":
    # Show the layout: patches in colours (corner colour attribute), the original hidden.
    obj.hide_render = True
    shown = layout
    colors = layout.data.color_attributes
    if "quad_patch_color" in colors:
        colors.active_color = colors["quad_patch_color"]

scene = bpy.context.scene
center = sum((obj.matrix_world @ v.co for v in obj.data.vertices), obj.location * 0) / len(obj.data.vertices)
bpy.ops.object.camera_add(location=center + type(center)((4.5, -5.5, 5.0)))
camera = bpy.context.active_object
target = bpy.data.objects.new("CameraTarget", None)
target.location = center
scene.collection.objects.link(target)
track = camera.constraints.new("TRACK_TO")
track.target = target
scene.camera = camera
scene.render.engine = "BLENDER_WORKBENCH"
scene.display.shading.color_type = "VERTEX" if shown is not obj else "OBJECT"
scene.display.shading.show_cavity = True
scene.display.shading.show_object_outline = True
scene.render.resolution_x = scene.render.resolution_y = 640
scene.render.filepath = str(out_dir / "demo.png")
bpy.ops.render.render(write_still=True)



def export_obj(selected, path):
    bpy.ops.object.select_all(action="DESELECT")
    selected.select_set(True)
    bpy.context.view_layer.objects.active = selected
    if hasattr(bpy.ops.wm, "obj_export"):
        bpy.ops.wm.obj_export(filepath=str(path), export_selected_objects=True, export_materials=False, export_uv=True)


export_obj(shown, out_dir / "demo.obj")
# The quad mesh: its patches in colours, its edges drawn by a wireframe modifier for the picture.
if quads is not None:
    export_obj(quads, out_dir / "demo_quads.obj")
    shown.hide_render = True
    quads.hide_render = False
    wire = quads.modifiers.new("edges", "WIREFRAME")
    wire.thickness, wire.use_replace, wire.use_even_offset = 0.012, False, False
    if "quad_patch_color" in quads.data.color_attributes:
        quads.data.color_attributes.active_color = quads.data.color_attributes["quad_patch_color"]
    scene.render.filepath = str(out_dir / "demo_quads.png")
    bpy.ops.render.render(write_still=True)
    quads.modifiers.remove(wire)
    shown.hide_render = False
bpy.ops.wm.save_as_mainfile(filepath=str(out_dir / "demo.blend"))

field = stats.get("field", {})
print("QuadMatch demo:", result)
print(f"  mesh: {stats['input']['faces']} faces, genus {stats['input']['genus']}, "
      f"{field.get('feature_edges', 0)} feature edges")
print(f"  singularities: {field.get('count')} (index sum x4 = {field.get('index_sum4')})")
if stats.get("graph"):
    g, m = stats["graph"], stats["matching"]
    print(f"  graph: {g['ports']} ports, {g['edges']} candidate separatrices, {g['conflicts']} conflicts")
    print(f"  matching: {m['status']}, {m['chosen_edges']} separatrices chosen, objective {m['objective']:.1f}")
if stats.get("layout"):
    lay = stats["layout"]
    rsd = "n/a" if lay["rsd_angles_percent"] is None else f"{lay['rsd_angles_percent']:.1f}"  # null: no corner angle
    print(f"  layout: {lay['patches']} patches, {'valid' if lay['valid'] else 'NOT valid'} "
          f"({lay['non_quad_patches']} non-quad), corner-angle RSD {rsd}%")
if stats.get("not_implemented"):
    print(f"  NOT IMPLEMENTED YET: '{stats['not_implemented']}'")
print(f"  result object: '{shown.name}' (seams, UV map 'QuadLayout', face attribute 'quad_patch')")
if stats.get("quad_mesh"):
    q = stats["quad_mesh"]
    print(f"  quad mesh '{quads.name}': {q['quads']} quads, {q['vertices']} vertices, {q['irregular_vertices']} "
          f"irregular, Euler characteristic {q['euler_characteristic']}, {q['flipped_quads']} flipped")
print(f"  wrote {out_dir}/demo.png, demo.blend, demo.obj, stats.json" + (", demo_quads.png, demo_quads.obj" if quads else ""))
