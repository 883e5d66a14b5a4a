"""The only module that imports the compiled core. Everything else asks load()."""

_module = None
_error = None


def load():
    """Return the native module, or raise ImportError with a message a user can act on."""
    global _module, _error
    if _module is not None:
        return _module
    if _error is None:
        try:
            from . import _native  # noqa: PLC0415

            _module = _native
            return _module
        except ImportError as exc:  # wrong Python ABI, missing shared libraries
            _error = (
                f"QuadMatch's native core could not be loaded ({exc}). The add-on must be built for this "
                "Blender's Python; rebuild it with 'python3 build_addon.py build'."
            )
    raise ImportError(_error)
