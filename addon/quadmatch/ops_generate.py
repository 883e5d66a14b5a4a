"""Generate Quad Layout: reads the active mesh, runs the native pipeline off the main thread
(modal + timer, Esc cancels) or synchronously in background mode, and reports the result."""

import json
import time

import bpy
import numpy as np

from . import apply_result, beautify, mesh_io, native, ops_repair
from .core.job import LayoutJob

# The last run's native session, keyed by everything but alpha: changing alpha (e.g. in the redo
# panel) re-solves on the kept graph instead of recomputing field, parameterization and graph.
_session_cache = {"key": None, "session": None}


def _number(value, spec):
    """A stats number formatted, or 'n/a' where the stats hold none (JSON null)."""
    return "n/a" if value is None else format(value, spec)


def _summary(stats):
    field = stats.get("field", {})
    lines = [f"Faces: {stats['input']['faces']} ({stats['input']['face_type']}), genus {stats['input']['genus']}"]
    lines += [f"Warning: {warning}" for warning in stats["input"].get("warnings", [])]  # e.g. loose vertices dropped
    if stats.get("beautified_edges"):
        lines.append(f"Beautified: {stats['beautified_edges']} edges between flat triangles rotated first")
    quad = stats.get("quad", {})
    if quad.get("used"):
        lines.append(f"Follows the quads: {quad['irregular_vertices']} irregular vertices, base complex "
                     f"{quad['base_complex_patches']} patches (turn 'Follow the quads' off for a cross field's layout)")
    elif quad.get("not_followed_because"):
        lines.append(f"Quads not followed: {quad['not_followed_because']}")
    if field:
        pairs = field.get("cancelled_dipoles", 0) + field.get("smoothed_copy_cancelled_dipoles", 0)
        cancelled = f", {pairs} close pairs cancelled" if pairs else ""
        if field.get("pairs_kept_kept"):
            cancelled = ", close pairs kept: cancelling them left no valid layout"
        if field.get("pairs_not_cancelled_because"):
            cancelled = f", close pairs not cancelled: {field['pairs_not_cancelled_because']}"
        lines.append(f"Singularities: {field['count']} (index sum x4 = {field['index_sum4']}{cancelled})")
        noise = field.get("sharp_noise_edges", 0)
        left_out = f" ({noise} more above the auto-sharp angle left out: slivers and spurs of the tessellation)" \
            if noise else ""
        if field.get("creases_let_go_kept"):
            left_out += (f" ({field['sharp_edges_let_go']} more above the auto-sharp angle let go at corners the "
                         "layout could not follow: with them it was not valid)")
        lines.append(f"Feature edges: {field['feature_edges']}{left_out}")
        if field.get("jagged_rims", {}).get("note"):
            lines.append(f"Note: {field['jagged_rims']['note']}")
    if stats.get("graph"):
        graph = stats["graph"]
        grown = " (grown without the spiral stop: the first graph had no perfect matching)" \
            if graph.get("spiral_stop_lifted_kept") else ""
        if graph.get("longer_isolines_kept"):
            grown = " (isolines grown to twice Lmax: the shorter graphs had no conflict-free perfect matching)"
        lines.append(f"Graph: {graph['edges']} edges, {graph['conflicts']} conflicts{grown}")
    if stats.get("matching"):
        matching = stats["matching"]
        searched = " (from the local search: CBC found no conflict-free start; a longer time limit may give fewer patches)" \
            if matching.get("local_search_found") else ""
        near = f" ({matching['message'].split(';')[0]})" if matching["status"] == "near_optimal" else ""
        lines.append(f"Matching: {matching['status']}{near}, {matching['chosen_edges']} separatrices{searched}")
        if matching.get("failed_library_check"):  # the solver's own debug check failed; the run went on without it
            lines.append(f"Warning: {matching['message']} (not proven optimal; please report it with the mesh)")
    if stats.get("layout"):
        layout = stats["layout"]
        lines.append(f"Patches: {layout['patches']} ({'valid' if layout['valid'] else 'NOT valid'}), "
                     f"RSD {_number(layout.get('rsd_angles_percent'), '.1f')}%")
        if layout.get("invalid_because"):
            lines.append(f"Not valid because {layout['invalid_because']}")
        if "uv_angle_distortion" in layout:
            means = [_number(layout[name]["mean"], ".2f") for name in ("uv_angle_distortion", "uv_area_distortion",
                                                                        "uv_sized_angle_distortion", "uv_sized_area_distortion")]
            lines.append(f"UV distortion (mean, 1 = none): angle {means[0]}, area {means[1]}; in integer rectangles "
                         f"{means[2]}, {means[3]}")
        if layout.get("uv_collapsed"):
            lines.append(f"UV: {layout['uv_collapsed']} faces squeezed to nearly nothing (left out of the means)")
        if layout.get("uv_flipped"):
            where = layout.get("uv_flipped_patches", [])
            lines.append(f"UV: {layout['uv_flipped']} triangles flipped, in patch{'es' if len(where) > 1 else ''} "
                         f"{', '.join(map(str, where))} (marked flawed)")
    if stats.get("quad_mesh"):
        quads = stats["quad_mesh"]
        lines.append(f"Quad mesh: {quads['quads']} quads, {quads['vertices']} vertices, {quads['irregular_vertices']} "
                     f"irregular; corner angles off 90 by {_number(quads['angle_deviation_deg']['mean'], '.1f')} "
                     "degrees on average")
        flaws = [f"{quads[key]} {text}" for key, text in (
            ("flipped_quads", "quads flipped"), ("degenerate_quads", "quads left out (folded onto a corner)"),
            ("non_manifold_edges", "non-manifold edges (choose a smaller Quad size)")) if quads.get(key)]
        if flaws:
            lines.append(f"Quad mesh: {', '.join(flaws)}")
    elif stats.get("quad_mesh_error"):
        lines.append(f"No quad mesh: {stats['quad_mesh_error']}")
    for name, seconds in stats.get("timings_s", {}).items():
        lines.append(f"{name}: {_number(seconds, '.3f')} s")
    return "\n".join(lines)


def active_mesh_in_object_mode(cls, context):
    """The poll of the operators that read and replace the whole mesh; when it fails, the reason
    Blender shows on the greyed-out button (poll_message_set, 3.0 and later)."""
    obj = context.active_object
    why = None
    if obj is None or obj.type != "MESH":
        why = "Select a mesh object (make it the active one)"
    elif context.mode != "OBJECT":
        why = "Switch to Object Mode: this reads and replaces the whole mesh"
    if why and hasattr(cls, "poll_message_set"):
        cls.poll_message_set(why)
    return why is None


class QUADMATCH_OT_layout(bpy.types.Operator):
    """Compute a coarse pure-quad patch layout of the active mesh"""

    bl_idname = "mesh.quadmatch_layout"
    bl_label = "Generate Quad Layout"
    bl_options = {"REGISTER", "UNDO"}

    alpha: bpy.props.FloatProperty(
        name="Alpha", default=5.0, min=0.0, max=1e6, soft_max=100.0,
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
        description="Time allowed for the matching solve. A layout that is not valid is tried again in other "
                    "ways only within twice this time of its run's start")
    field_guidance: bpy.props.EnumProperty(
        name="Field follows", default="AUTO",
        items=(("AUTO", "Automatic", "The smoothed surface where the surface's own curvature is noise (a scan or "
                                     "sculpt), else the surface itself; if the layout is not valid, the other"),
               ("SURFACE", "Surface", "The surface's own curvature (CAD parts, clean meshes)"),
               ("SMOOTHED", "Smoothed surface", "The curvature of a copy smoothed over Field smoothing: bumps "
                                                "smaller than that neither turn the layout nor add patches")),
        description="What the cross field, and so the layout, is aligned to")
    field_smoothing: bpy.props.FloatProperty(
        name="Field smoothing", default=0.01, min=0.0, max=0.2, precision=3,
        description="Distance the smoothed copy is smoothed over, as a fraction of the bounding-box diagonal")
    dipole_radius: bpy.props.FloatProperty(
        name="Cancel singularity pairs", default=0.0, min=0.0, max=0.2, precision=3,
        description="Cancel pairs of opposite singularities closer than this fraction of the bounding-box diagonal "
                    "(fewer, larger patches on bumpy meshes; the field then turns more inside them). 0 = keep them")
    use_sharp: bpy.props.BoolProperty(
        name="Use marked sharp edges", default=True,
        description="Edges marked sharp are hard constraints of the layout")
    sharp_angle: bpy.props.FloatProperty(
        name="Auto-sharp angle", default=0.0, min=0.0, max=179.0,
        description="Also treat edges above this dihedral angle (degrees) as sharp; 0 = off")
    use_seams: bpy.props.BoolProperty(
        name="Seams as constraints", default=False,
        description="Edges marked as UV seams are hard constraints too")
    use_material_boundaries: bpy.props.BoolProperty(
        name="Material boundaries", default=False,
        description="Edges between faces of different materials are hard constraints")
    use_face_sets: bpy.props.BoolProperty(
        name="Face-set boundaries", default=False,
        description="Edges between different sculpt face sets are hard constraints")
    use_quad_structure: bpy.props.BoolProperty(
        name="Follow the quads", default=True,
        description="On a pure quad mesh, lay out along its edges from its irregular vertices: patches are unions of "
                    "its quads and the mesh is not split. Off: a cross field on its triangulation decides, which is "
                    "far coarser where the quads have many irregular or high-valence vertices (a subdivided "
                    "cylinder's poles: 128 patches with the quads, 6 without). Quads with over a quarter of their "
                    "vertices irregular, over 100 (a voxel remesh's), are left to the cross field either way")
    use_modifiers: bpy.props.BoolProperty(
        name="Use modifiers", default=False,
        description="Lay out the mesh with its modifiers applied (the result then goes into a new object)")
    beautify_flat: bpy.props.BoolProperty(
        name="Beautify flat triangles", default=False,
        description="First rotate the edges between triangles in one plane as Beautify Faces does, where that "
                    "moves no material, seam, mark, UV or other attribute: long slivers (text converted to a mesh, "
                    "CAD exports) give jagged patch boundaries and extra singularities. The shape does not change; "
                    "the triangulation of those flat parts does, also where no layout curve cuts them")
    parameterization_uv: bpy.props.StringProperty(
        name="Parameterization UV map", default="",
        description="Use this UV map as the parameterization instead of computing one. It must be periodic: "
                    "across every edge the two faces' UVs agree up to a quarter turn and a shift (a field-aligned "
                    "or seamless map, e.g. from a quad remesher; not an ordinary unwrap). Empty: compute one")
    output: bpy.props.EnumProperty(
        name="Output", default="IN_PLACE",
        items=(("IN_PLACE", "Modify mesh", "Replace the mesh by the mesh split along the layout (undo restores it)"),
               ("NEW_OBJECT", "New object", "Put the split mesh into a new object and keep the original")),
        description="Where the split mesh goes")
    uv_mode: bpy.props.EnumProperty(
        name="UVs", default="PER_PATCH",
        items=(("PER_PATCH", "Per-patch squares", "Every patch fills the unit square (for tiling textures)"),
               ("SIZED", "Integer rectangles", "Every patch is a rectangle of integer size; the lengths agree "
                                                "across every patch boundary (seamless texel density)"),
               ("ATLAS", "Packed atlas", "The integer rectangles packed into one texture, without overlap")),
        description="How the per-patch UVs of the map 'QuadLayout' are arranged")
    quad_mesh: bpy.props.BoolProperty(
        name="Quad mesh", default=False,
        description="Also make a quad mesh of a valid layout, in a new object '<name>_QuadMesh': each patch a "
                    "grid of quads, the grids meeting point for point along the patch boundaries, every vertex "
                    "on the surface")
    quad_size: bpy.props.FloatProperty(
        name="Quad size", default=1.0, min=0.05, soft_max=20.0,
        description="Quad edge length of the quad mesh, in units of Sizing x the bounding-box diagonal (on a quad "
                    "mesh laid out along its quads: its quads). 1: the integer rectangles' grid; 2: about a quarter "
                    "of the quads")

    _job = None
    _timer = None
    _started = 0.0
    _cache_key = None
    _object_name = None
    _fingerprint = None
    _source_name = None
    _linear = None  # the object's shape-changing linear part, or None
    _beautified_edges = 0  # edges beautify_flat rotated in the mesh laid out

    @classmethod
    def poll(cls, context):
        return active_mesh_in_object_mode(cls, context)

    def _source_mesh(self, context, obj):
        """The mesh to lay out: the object's own, or a copy of the evaluated one (modifiers applied);
        with beautify_flat a copy whose flat triangles were beautified, when any were."""
        self._beautified_edges = 0
        if self.use_modifiers:
            evaluated = obj.evaluated_get(context.evaluated_depsgraph_get())
            mesh = bpy.data.meshes.new_from_object(evaluated)
            mesh.name = "QuadMatchEvaluated"
            self._source_name = mesh.name
        else:
            mesh = obj.data
        candidates = beautify.flippable_edges(mesh) if self.beautify_flat else ()
        if len(candidates):
            if mesh is obj.data:
                mesh = obj.data.copy()  # (the same edge order)
                mesh.name = "QuadMatchBeautified"
                self._source_name = mesh.name
            self._beautified_edges = beautify.beautify_flat_triangles(mesh, candidates)
        return mesh

    def _drop_source(self):
        if self._source_name and self._source_name in bpy.data.meshes:
            bpy.data.meshes.remove(bpy.data.meshes[self._source_name])
        self._source_name = None

    def _make_job(self, context):
        module = native.load()
        obj = context.active_object
        self._object_name = obj.name
        self._fingerprint = mesh_io.mesh_fingerprint(obj.data)
        source = self._source_mesh(context, obj)
        vertices, faces, sharp = mesh_io.read_mesh(source, self.use_sharp, self.use_seams,
                                                   self.use_material_boundaries, self.use_face_sets)
        # An object scaled unevenly is laid out as it looks (its split mesh is mapped back below).
        self._linear = mesh_io.shape_transform(obj.matrix_world)
        if self._linear is not None:
            vertices = (vertices @ self._linear.T).astype(np.float32)  # as Blender would store them
        options = {
            "alpha": self.alpha, "rho": self.rho, "sizing": self.sizing, "lmax_factor": self.lmax_factor,
            "time_limit": self.time_limit, "sharp_angle": self.sharp_angle,
            "field_guidance": self.field_guidance.lower(), "field_smoothing": self.field_smoothing,
            "dipole_radius": self.dipole_radius, "use_quad_structure": self.use_quad_structure,
        }
        if self.parameterization_uv:
            options["given_uv"] = mesh_io.read_uv_map(source, self.parameterization_uv)
        key = (obj.name, mesh_io.mesh_fingerprint(source), self.use_sharp, self.use_seams,
               self.use_material_boundaries, self.use_face_sets, self.use_modifiers, self.beautify_flat, self.rho,
               self.sizing, self.lmax_factor, self.time_limit, self.sharp_angle, self.field_guidance,
               self.field_smoothing, self.dipole_radius, self.use_quad_structure, self.parameterization_uv,
               None if self._linear is None else self._linear.tobytes(),
               hash(options["given_uv"].tobytes()) if "given_uv" in options else None)
        session = _session_cache["session"] if _session_cache["key"] == key else None
        self._cache_key = key
        return LayoutJob(module, vertices, faces, sharp, options, session=session,
                         quad_size=self.quad_size if self.quad_mesh else None)

    def execute(self, context):
        try:
            job = self._make_job(context)
        except (ImportError, KeyError) as exc:
            self._drop_source()
            self.report({"ERROR"}, exc.args[0] if exc.args else str(exc))
            return {"CANCELLED"}
        self._started = time.perf_counter()
        return self._finish(context, job.run_here())

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        try:
            self._job = self._make_job(context).start()
        except (ImportError, KeyError) as exc:
            self._drop_source()
            self.report({"ERROR"}, exc.args[0] if exc.args else str(exc))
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
                self.report({"ERROR"}, f"QuadMatch: {job.error}{ops_repair.repair_hint(str(job.error))}")
            else:
                self.report({"ERROR"}, f"QuadMatch failed: {job.error}")
            self._drop_source()
            return {"CANCELLED"}
        stats = job.result
        stats["beautified_edges"] = self._beautified_edges
        quad_mesh = stats.pop("quad_mesh", None)  # the arrays; their stats stay
        if quad_mesh is not None:
            stats["quad_mesh"] = quad_mesh.pop("stats")
        _session_cache["key"], _session_cache["session"] = self._cache_key, job.session
        last = context.scene.quadmatch_last_run
        last.summary = _summary(stats)
        last.singularities = stats.get("field", {}).get("count", -1)
        last.seconds = time.perf_counter() - self._started
        stats.pop("curves", None)
        layout_mesh = stats.pop("layout_mesh", None)
        last.stats_json = json.dumps(stats)
        missing = stats.get("not_implemented")
        obj = bpy.data.objects.get(self._object_name or "")
        if obj is None or obj.type != "MESH" or mesh_io.mesh_fingerprint(obj.data) != self._fingerprint:
            self._drop_source()
            self.report({"ERROR"}, "QuadMatch: the mesh was changed or removed while the layout was computed; "
                                   "nothing was written (run it again)")
            return {"CANCELLED"}
        output = "NEW_OBJECT" if self.use_modifiers else self.output
        layout = None
        if layout_mesh is not None:
            if self._linear is not None:  # back into the object's own coordinates
                layout_mesh["vertices"] = np.asarray(layout_mesh["vertices"]) @ np.linalg.inv(self._linear).T
            source = bpy.data.meshes.get(self._source_name) if self._source_name else None
            quads = ""
            try:
                if quad_mesh is not None:  # (first: in place, the layout replaces the faces it reads)
                    if self._linear is not None:
                        quad_mesh["vertices"] = np.asarray(quad_mesh["vertices"]) @ np.linalg.inv(self._linear).T
                    quad_object = apply_result.apply_quad_mesh(obj, quad_mesh, source)
                    quads = f"; quad mesh '{quad_object.name}': {len(quad_object.data.polygons)} quads"
                layout = apply_result.apply_layout(obj, layout_mesh, output, self.uv_mode, source)
            finally:
                self._drop_source()
            if quad_mesh is None and stats.get("quad_mesh_error"):
                quads = f"; no quad mesh: {stats['quad_mesh_error']}"
            patches = stats.get("layout", {})
            where = f"'{layout.name}'" + ("" if output == "IN_PLACE" else " (the original is unchanged)")
            flipped = patches.get("uv_flipped", 0)
            if patches.get("valid") and flipped:
                count = len(patches.get("uv_flipped_patches", []))
                self.report({"WARNING"}, f"QuadMatch: {patches.get('patches')} quad patches in {where}, but "
                                         f"{flipped} UV triangles are flipped in {count} "
                                         f"patch{'es' if count > 1 else ''} (degenerate where the parameterization "
                                         "folds, e.g. at a crease's tip); 'Select Flawed Patches' selects them")
            elif patches.get("valid"):
                self.report({"INFO"}, f"QuadMatch: {patches.get('patches')} quad patches in {where}: seams, UV map "
                                      f"'QuadLayout', attribute 'quad_patch'{quads}")
            else:
                why = patches.get("invalid_because") or "try another alpha"
                self.report({"WARNING"}, f"QuadMatch: the layout in {where} is NOT a valid quad layout: "
                                         f"{patches.get('non_quad_patches')} of {patches.get('patches')} patches are "
                                         f"not quads ({why}); 'Select Flawed Patches' selects them{quads}")
            return {"FINISHED"}
        self._drop_source()
        if missing:
            self.report({"WARNING"}, f"QuadMatch: computed up to '{stats['completed_stage']}'; stage '{missing}' is "
                                     "not implemented, so the mesh is unchanged")
            return {"FINISHED"}
        self.report({"ERROR"}, f"QuadMatch: {stats.get('failure') or 'no layout was found'}; the mesh is unchanged")
        return {"CANCELLED"}


def active_mesh_has(context, attribute):
    """The active object is a mesh with this attribute (one a layout wrote)."""
    obj = context.active_object
    return obj is not None and obj.type == "MESH" and attribute in obj.data.attributes


class QUADMATCH_OT_select_boundaries(bpy.types.Operator):
    """Select the patch boundary edges (the seams QuadMatch wrote) of the active mesh, in edit mode"""

    bl_idname = "mesh.quadmatch_select_boundaries"
    bl_label = "Select Patch Boundaries"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return active_mesh_has(context, "quad_patch")

    def execute(self, context):
        import bmesh

        obj = context.active_object
        if context.mode != "EDIT_MESH":
            bpy.ops.object.mode_set(mode="EDIT")
        bm = bmesh.from_edit_mesh(obj.data)
        bm.select_mode = {"EDGE"}
        for element in (*bm.faces, *bm.edges, *bm.verts):
            element.select_set(False)
        count = 0
        for edge in bm.edges:
            if edge.seam:
                edge.select_set(True)
                count += 1
        bm.select_flush_mode()
        bmesh.update_edit_mesh(obj.data)
        context.tool_settings.mesh_select_mode = (False, True, False)
        self.report({"INFO"}, f"QuadMatch: {count} patch boundary edges selected")
        return {"FINISHED"}


class QUADMATCH_OT_select_flawed(bpy.types.Operator):
    """Select the faces of the patches that are not quads (an invalid layout's) or have flipped UVs, in edit mode"""

    bl_idname = "mesh.quadmatch_select_flawed"
    bl_label = "Select Flawed Patches"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return active_mesh_has(context, apply_result.FLAWED)

    def execute(self, context):
        obj = context.active_object
        if context.mode == "EDIT_MESH":
            bpy.ops.object.mode_set(mode="OBJECT")  # the attribute and the selection are read in object mode
        mesh = obj.data
        flawed = np.zeros(len(mesh.polygons), dtype=bool)
        mesh.attributes[apply_result.FLAWED].data.foreach_get("value", flawed)
        mesh.vertices.foreach_set("select", np.zeros(len(mesh.vertices), dtype=bool))
        mesh.edges.foreach_set("select", np.zeros(len(mesh.edges), dtype=bool))
        mesh.polygons.foreach_set("select", flawed)
        bpy.ops.object.mode_set(mode="EDIT")
        context.tool_settings.mesh_select_mode = (False, False, True)
        bpy.ops.mesh.select_mode(type="FACE")
        self.report({"INFO"}, f"QuadMatch: {int(flawed.sum())} faces of flawed patches selected")
        return {"FINISHED"}


classes = (QUADMATCH_OT_layout, QUADMATCH_OT_select_boundaries, QUADMATCH_OT_select_flawed)

register, unregister = bpy.utils.register_classes_factory(classes)
