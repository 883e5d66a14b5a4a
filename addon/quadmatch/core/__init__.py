"""Blender-free helpers of the add-on (importable without bpy)."""
