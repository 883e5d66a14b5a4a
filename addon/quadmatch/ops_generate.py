"""Generate Quad Layout: reads the active mesh, runs the native pipeline off the main thread
(modal + timer, Esc cancels) or synchronously in background mode, and reports the result."""

import json
import time

import bpy

from . import apply_result, mesh_io, native
from .core.job import LayoutJob

# The last run's native session, keyed by everything but alpha: changing alpha (e.g. in the redo
# panel) re-solves on the kept graph instead of recomputing field, parameterization and graph.
_session_cache = {"key": None, "session": None}


def _summary(stats):
    field = stats.get("field", {})
    lines = [f"Faces: {stats['input']['faces']} ({stats['input']['face_type']}), genus {stats['input']['genus']}"]
    if field:
        lines.append(f"Singularities: {field['count']} (index sum x4 = {field['index_sum4']})")
        lines.append(f"Feature edges: {field['feature_edges']}")
    if stats.get("graph"):
        lines.append(f"Graph: {stats['graph']['edges']} edges, {stats['graph']['conflicts']} conflicts")
    if stats.get("matching"):
        lines.append(f"Matching: {stats['matching']['status']}, {stats['matching']['chosen_edges']} separatrices")
    if stats.get("layout"):
        layout = stats["layout"]
        lines.append(f"Patches: {layout['patches']} ({'valid' if layout['valid'] else 'NOT valid'}), "
                     f"RSD {layout['rsd_angles_percent']:.1f}%")
    for name, seconds in stats.get("timings_s", {}).items():
        lines.append(f"{name}: {seconds:.3f} s")
    return "\n".join(lines)


class QUADMATCH_OT_layout(bpy.types.Operator):
    """Compute a coarse pure-quad patch layout of the active mesh"""

    bl_idname = "mesh.quadmatch_layout"
    bl_label = "Generate Quad Layout"
    bl_options = {"REGISTER", "UNDO"}

    alpha: bpy.props.FloatProperty(
        name="Alpha", default=5.0, min=0.0, soft_max=100.0,
        description="Balance between coarse layouts (small) and well-aligned, square patches (large)")
    rho: bpy.props.FloatProperty(
        name="Rho", default=10.0, min=1.01, soft_max=100.0,
        description="Spiral stop: an isoline stops when it grows this much faster than the one it keeps crossing")
    sizing: bpy.props.FloatProperty(
        name="Sizing", default=0.01, min=1e-4, max=1.0,
        description="Parametric unit as a fraction of the bounding-box diagonal")
    lmax_factor: bpy.props.FloatProperty(
        name="Lmax factor", default=3.0, min=0.1, soft_max=20.0,
        description="Longest separatrix, in bounding-box diagonals")
    time_limit: bpy.props.FloatProperty(
        name="Time limit (s)", default=60.0, min=0.1, soft_max=600.0,
        description="Time allowed for the matching solve")
    use_sharp: bpy.props.BoolProperty(
        name="Use marked sharp edges", default=True,
        description="Edges marked sharp are hard constraints of the layout")
    sharp_angle: bpy.props.FloatProperty(
        name="Auto-sharp angle", default=0.0, min=0.0, max=179.0,
        description="Also treat edges above this dihedral angle (degrees) as sharp; 0 = off")

    _job = None
    _timer = None
    _started = 0.0
    _cache_key = None

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH" and context.mode == "OBJECT"

    def _make_job(self, context):
        module = native.load()
        obj = context.active_object
        vertices, faces, sharp = mesh_io.read_mesh(obj.data, self.use_sharp)
        options = {
            "alpha": self.alpha, "rho": self.rho, "sizing": self.sizing, "lmax_factor": self.lmax_factor,
            "time_limit": self.time_limit, "sharp_angle": self.sharp_angle,
        }
        key = (obj.name, mesh_io.mesh_fingerprint(obj.data), self.use_sharp, self.rho, self.sizing,
               self.lmax_factor, self.time_limit, self.sharp_angle)
        session = _session_cache["session"] if _session_cache["key"] == key else None
        self._cache_key = key
        return LayoutJob(module, vertices, faces, sharp, options, session=session)

    def execute(self, context):
        try:
            job = self._make_job(context)
        except ImportError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._started = time.perf_counter()
        return self._finish(context, job.run_here())

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        try:
            self._job = self._make_job(context).start()
        except ImportError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._started = time.perf_counter()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, 100)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.cancel()
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        stage, fraction = None, None
        while not self._job.events.empty():
            stage, fraction = self._job.events.get_nowait()
        if stage is not None:
            context.window_manager.progress_update(int(100 * fraction))
            context.workspace.status_text_set(f"QuadMatch: {stage} ({100 * fraction:.0f}%) - Esc to cancel")
        if not self._job.done:
            return {"RUNNING_MODAL"}
        self._cleanup(context)
        return self._finish(context, self._job)

    def _cleanup(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def _finish(self, context, job):
        module = native.load()
        if job.error is not None:
            if isinstance(job.error, module.CancelledError):
                self.report({"WARNING"}, "QuadMatch: cancelled; the mesh is unchanged")
            elif isinstance(job.error, (module.InputError, ValueError, TypeError)):
                self.report({"ERROR"}, f"QuadMatch: {job.error}")
            else:
                self.report({"ERROR"}, f"QuadMatch failed: {job.error}")
            return {"CANCELLED"}
        stats = job.result
        _session_cache["key"], _session_cache["session"] = self._cache_key, job.session
        last = context.scene.quadmatch_last_run
        last.summary = _summary(stats)
        last.singularities = stats.get("field", {}).get("count", -1)
        last.seconds = time.perf_counter() - self._started
        curves = stats.pop("curves", None)
        layout_mesh = stats.pop("layout_mesh", None)
        last.stats_json = json.dumps(stats)
        missing = stats.get("not_implemented")
        if layout_mesh is not None:
            layout = apply_result.build_layout_object(context.active_object, layout_mesh)
        else:
            layout = apply_result.show_layout_curves(context.active_object, curves)
        if layout_mesh is not None:
            patches = stats.get("layout", {})
            if patches.get("valid"):
                self.report({"INFO"}, f"QuadMatch: {patches.get('patches')} quad patches in '{layout.name}' "
                                      "(seams, UV map 'QuadLayout', attribute 'quad_patch'); the original is unchanged")
            else:
                self.report({"WARNING"}, f"QuadMatch: the layout in '{layout.name}' is NOT a valid quad layout: "
                                         f"{patches.get('non_quad_patches')} of {patches.get('patches')} patches are "
                                         "not quads (try another alpha)")
        elif missing and layout is not None:
            patches = stats.get("layout", {})
            quality = "valid" if patches.get("valid") else f"{patches.get('non_quad_patches')} non-quad"
            self.report({"WARNING"}, f"QuadMatch: {len(curves)} layout curves in '{layout.name}', "
                                     f"{patches.get('patches')} patches ({quality}); '{missing}' is not implemented "
                                     "yet, so the mesh itself is unchanged")
        elif missing:
            self.report({"WARNING"}, f"QuadMatch: computed up to '{stats['completed_stage']}'; stage '{missing}' is "
                                     "not implemented yet, so the mesh is unchanged")
        elif stats.get("failure"):
            self.report({"ERROR"}, f"QuadMatch: {stats['failure']}")
            return {"CANCELLED"}
        return {"FINISHED"}


classes = (QUADMATCH_OT_layout,)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
