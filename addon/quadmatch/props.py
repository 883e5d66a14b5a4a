"""Operator options live on the operator (redo panel); the scene keeps the last run's summary."""

import bpy


class QUADMATCH_PG_last_run(bpy.types.PropertyGroup):
    summary: bpy.props.StringProperty(name="Last run", default="")
    singularities: bpy.props.IntProperty(name="Singularities", default=-1)
    seconds: bpy.props.FloatProperty(name="Time (s)", default=0.0)
    stats_json: bpy.props.StringProperty(name="Stats JSON", default="")


classes = (QUADMATCH_PG_last_run,)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.quadmatch_last_run = bpy.props.PointerProperty(type=QUADMATCH_PG_last_run)


def unregister():
    del bpy.types.Scene.quadmatch_last_run
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
