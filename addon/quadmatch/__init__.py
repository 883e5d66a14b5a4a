# QuadMatch: perfect-matching quad layouts for manifold meshes (Blender add-on).
bl_info = {
    "name": "QuadMatch",
    "author": "QuadMatch developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > QuadMatch",
    "description": "Coarse pure-quad patch layouts from the perfect-matching method (SGP 2015)",
    "category": "Mesh",
}

if "bpy" in locals():  # script reload
    import importlib

    for _name in ("native", "mesh_io", "apply_result", "props", "ops_generate", "ops_repair", "ui"):
        if _name in locals():
            importlib.reload(locals()[_name])

import bpy  # noqa: E402

from . import apply_result, mesh_io, native, ops_generate, ops_repair, props, ui  # noqa: E402,F401

_modules = (props, ops_generate, ops_repair, ui)


def register():
    for module in _modules:
        module.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()
