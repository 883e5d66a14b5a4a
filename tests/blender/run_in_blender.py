"""Host-side runner: starts headless Blender on a test script with temporary user dirs and a PATH
without pyenv/virtualenv Pythons (Blender derives its Python home from the first python3.11 on PATH).
Usage: run_in_blender.py [--window] SCRIPT [ARGS...]; exits with Blender's exit code.
--window runs Blender with a real window on a virtual X server (xvfb-run), for what needs one (undo)."""

import os
import subprocess
import sys
import tempfile
from pathlib import Path


def main():
    window = sys.argv[1] == "--window"
    script, args = (sys.argv[2], sys.argv[3:]) if window else (sys.argv[1], sys.argv[2:])
    with tempfile.TemporaryDirectory(prefix="quadmatch-blender-") as tmp:
        env = {k: v for k, v in os.environ.items() if not k.startswith(("PYENV", "_PYENV", "VIRTUAL_ENV", "PYTHON"))}
        env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "/usr/bin:/bin").split(os.pathsep)
                                      if ".pyenv" not in p and "venv" not in p)
        for key, sub in (("HOME", "home"), ("BLENDER_USER_SCRIPTS", "scripts"), ("BLENDER_USER_CONFIG", "config"),
                         ("XDG_CONFIG_HOME", "xdg_config"), ("XDG_CACHE_HOME", "xdg_cache")):
            (Path(tmp) / sub).mkdir()
            env[key] = str(Path(tmp) / sub)
        if window:
            cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", "blender", "--factory-startup", "-noaudio",
                   "--python-exit-code", "1", "--python", script, "--", *args]
        else:
            cmd = ["blender", "--background", "--factory-startup", "-noaudio", "--python-exit-code", "1",
                   "--python", script, "--", *args]
        sys.exit(subprocess.run(cmd, env=env, timeout=600).returncode)


if __name__ == "__main__":
    main()
