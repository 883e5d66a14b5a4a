"""A layout run on a worker thread: progress through a queue, cancellation through a token.

With `session` (a native LayoutSession of the same mesh and options but alpha), the job only re-solves
the matching and the layout on the kept graph: the interactive "change alpha" path."""

import queue
import threading


class LayoutJob:
    def __init__(self, native, vertices, faces, sharp_edges, options, session=None, quad_size=None):
        self._native = native
        self._quad_size = quad_size  # also make the layout's quad mesh (result["quad_mesh"]) with it
        self._args = (vertices, faces, sharp_edges, options)
        self.session = session
        self.reused_graph = session is not None
        self.cancel_token = native.CancelToken()
        self.events = queue.Queue()
        self.result = None
        self.error = None
        self._thread = threading.Thread(target=self._run, name="quadmatch-layout", daemon=True)

    def start(self):
        self._thread.start()
        return self

    def run_here(self):
        """Synchronous run (background mode, scripts): same code path, no thread."""
        self._run()
        return self

    def cancel(self):
        self.cancel_token.cancel()

    @property
    def done(self):
        return not self._thread.is_alive() and (self.result is not None or self.error is not None)

    def _progress(self, stage, fraction):
        self.events.put((stage, fraction))

    def _run(self):
        vertices, faces, sharp, options = self._args
        try:
            if self.session is not None:
                self.result = self.session.resolve(options["alpha"], progress=self._progress,
                                                   cancel=self.cancel_token)
            else:
                self.session = self._native.LayoutSession(vertices, faces, sharp, options, progress=self._progress,
                                                          cancel=self.cancel_token)
                self.result = self.session.result()
            self.result["reused_graph"] = self.reused_graph
            if self._quad_size is not None:
                try:
                    self.result["quad_mesh"] = self.session.quad_mesh(self._quad_size)
                except self._native.InputError as exc:  # not valid, or far too many quads: the layout stands
                    self.result["quad_mesh_error"] = str(exc).removeprefix("no quad mesh: ")
        except Exception as exc:  # reported on the main thread
            self.error = exc
