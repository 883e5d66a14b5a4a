"""Render a QuadMatch layout headless (Workbench): patches in colours, layout curves as tubes.
    blender --background --factory-startup --python scripts/render_layout.py -- \
        LAYOUT.obj OUT.png [--curves CURVES.obj] [--stats STATS.json] [--view ELEV AZIM] [--size PX] [--yup]
        [--focus X Y Z RADIUS]   (zoom onto a point, e.g. a bad patch)
LAYOUT.obj is `quadmatch layout -o` output (one `g patch_K` group per patch). With --stats, the
patches the validation flagged (layout.bad_patches) are drawn red and all others in pastel colours."""

import colorsys
import json
import sys

import bpy
from mathutils import Vector

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from render_common import look_at, workbench  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:]
layout_path, out_path = args[0], args[1]
options = {"--curves": None, "--stats": None, "--view": None, "--size": None, "--yup": False, "--focus": None}
i = 2
while i < len(args):
    if args[i] == "--yup":  # the file is Y-up (most scanned models): turn it Z-up
        options["--yup"] = True
        i += 1
    elif args[i] == "--focus":
        options["--focus"] = tuple(float(a) for a in args[i + 1:i + 5])
        i += 5
    elif args[i] == "--view":
        options["--view"] = (float(args[i + 1]), float(args[i + 2]))
        i += 3
    else:
        options[args[i]] = args[i + 1]
        i += 2
elevation, azimuth = options["--view"] or (25.0, 35.0)
size = int(options["--size"] or 800)
bad = set()
if options["--stats"]:
    stats = json.load(open(options["--stats"]))
    bad = {b["patch"] for b in stats.get("layout", {}).get("bad_patches", [])}

bpy.ops.wm.read_factory_settings(use_empty=True)


def point(tokens):
    x, y, z = (float(t) for t in tokens[:3])
    return (x, -z, y) if options["--yup"] else (x, y, z)


# Parse the OBJ directly: one mesh, a face-corner colour per patch (fast for many patches).
vertices, faces, face_patch = [], [], []
patch = 0
with open(layout_path) as f:
    for line in f:
        if line.startswith("v "):
            vertices.append(point(line.split()[1:4]))
        elif line.startswith("g "):
            name = line.split()[1]
            patch = int(name.split("_")[-1]) if name.startswith("patch_") else 0
        elif line.startswith("f "):
            faces.append([int(tok.split("/")[0]) - 1 for tok in line.split()[1:]])
            face_patch.append(patch)
mesh = bpy.data.meshes.new("layout")
mesh.from_pydata(vertices, [], faces)
mesh.update()
colors = mesh.color_attributes.new("patch", "BYTE_COLOR", "CORNER")


def patch_color(p):
    if p in bad:
        return (0.9, 0.05, 0.05, 1.0)
    hue = (p * 0.618033988749895) % 1.0
    r, g, b = colorsys.hsv_to_rgb(hue, 0.35 + 0.2 * ((p * 7) % 3) / 2, 0.95)
    return (r, g, b, 1.0)


for poly in mesh.polygons:
    c = patch_color(face_patch[poly.index])
    for loop in poly.loop_indices:
        colors.data[loop].color = c
obj = bpy.data.objects.new("layout", mesh)
bpy.context.scene.collection.objects.link(obj)

corners = [Vector(v) for v in vertices] or [Vector()]
lo = Vector((min(c.x for c in corners), min(c.y for c in corners), min(c.z for c in corners)))
hi = Vector((max(c.x for c in corners), max(c.y for c in corners), max(c.z for c in corners)))
center, radius = (lo + hi) / 2, max((hi - lo).length / 2, 1e-9)
tube_radius = radius * 0.003
if options["--focus"]:
    x, y, z, r = options["--focus"]
    center, radius = Vector(point((x, y, z))), r

if options["--curves"]:
    # Polylines ("l" lines) as one curve object with a small bevel.
    points, lines = [], []
    with open(options["--curves"]) as f:
        for line in f:
            if line.startswith("v "):
                points.append(Vector(point(line.split()[1:4])))
            elif line.startswith("l "):
                lines.append([int(t) - 1 for t in line.split()[1:]])
    curve = bpy.data.curves.new("curves", "CURVE")
    curve.dimensions = "3D"
    curve.bevel_depth = tube_radius
    for idx in lines:
        spline = curve.splines.new("POLY")
        spline.points.add(len(idx) - 1)
        for k, j in enumerate(idx):
            spline.points[k].co = (*points[j], 1.0)
    curves = bpy.data.objects.new("curves", curve)
    curves.color = (0.05, 0.05, 0.08, 1)
    bpy.context.scene.collection.objects.link(curves)

scene = bpy.context.scene
look_at(scene, center, radius, elevation, azimuth, distance=2.7)
workbench(scene, "VERTEX", size, out_path)
scene.display.shading.show_cavity = True
scene.render.film_transparent = False
bpy.context.scene.world = bpy.data.worlds.new("world")
bpy.context.scene.world.color = (0.92, 0.92, 0.94)
bpy.ops.render.render(write_still=True)
print("wrote", out_path)
