#!/usr/bin/env python3
"""QuadMatch set-up, build, test and demo (standard library only).

    python3 build_addon.py setup   install the missing Debian packages
    python3 build_addon.py build   setup + CMake build (CLI, Python module, dist/quadmatch.zip)
    python3 build_addon.py test    build + every test through CTest
    python3 build_addon.py demo    build + headless Blender run on the embedded demo mesh -> out/demo/
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
BUILD = ROOT / "build"

# Everything the project needs from Debian 12 (see ../shared/design/toolchain.md).
PACKAGES = [
    # build
    "g++", "cmake", "ninja-build", "pkgconf", "libeigen3-dev", "libopenmesh-dev", "coinor-libcbc-dev",
    "liblemon-dev", "libsuitesparse-dev", "pybind11-dev", "python3-dev", "libgtest-dev", "libcli11-dev",
    "nlohmann-json3-dev",
    # an optimised BLAS for CHOLMOD's supernodal factorizations (3x faster than the reference BLAS)
    "libopenblas0-pthread",
    # run and test inside Blender (Debian's blender does not pull numpy)
    "blender", "python3-numpy",
    # headless pictures and windowed tests
    "libegl1", "libegl-mesa0", "libgl1-mesa-dri", "xvfb", "xauth",
]


def system_environment():
    """os.environ without a pyenv/virtualenv Python in front of the system one: Blender derives its
    Python home from the first python3.11 on PATH and would then miss Debian's numpy."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYENV", "_PYENV", "VIRTUAL_ENV", "PYTHONHOME",
                                                                     "PYTHONPATH"))}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if ".pyenv" not in p and "virtualenv" not in p and "/venv" not in p)
    return env


_clean = system_environment()
os.environ.clear()
os.environ.update(_clean)


def log(message):
    print(f"[build_addon] {message}", flush=True)


def run(cmd, **kwargs):
    log("$ " + " ".join(str(c) for c in cmd))
    return subprocess.run([str(c) for c in cmd], check=True, **kwargs)


def missing_packages():
    missing = []
    for package in PACKAGES:
        probe = subprocess.run(["dpkg-query", "-W", "-f=${Status}", package],
                               capture_output=True, text=True)
        if "install ok installed" not in probe.stdout:
            missing.append(package)
    return missing


def setup():
    if shutil.which("dpkg-query") is None:
        sys.exit("error: this set-up needs Debian (dpkg-query not found); install the packages listed in "
                 "build_addon.py by hand")
    missing = missing_packages()
    if not missing:
        log("all Debian packages present")
        return
    log("installing: " + " ".join(missing))
    if os.geteuid() == 0:
        prefix = []
    elif shutil.which("sudo"):
        prefix = ["sudo"]
    else:
        sys.exit("error: missing packages and no root/sudo; run:\n  apt-get update && apt-get install -y "
                 "--no-install-recommends " + " ".join(missing))
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    started = time.time()
    run(prefix + ["apt-get", "update", "-q"], env=env)
    run(prefix + ["apt-get", "install", "-y", "-q", "--no-install-recommends"] + missing, env=env)
    log(f"packages installed in {time.time() - started:.0f} s")


def blender_python():
    """The interpreter Blender embeds. Debian's Blender uses the system python3.11; sys.executable
    inside Blender is not trustworthy, so ask for its version and prefix."""
    blender = shutil.which("blender")
    if blender:
        probe = subprocess.run(
            [blender, "--background", "--factory-startup", "-noaudio", "--python-expr",
             "import sys; print('QMPY', sys.version_info[0], sys.version_info[1], sys.base_prefix)"],
            capture_output=True, text=True, timeout=120)
        for line in probe.stdout.splitlines():
            if line.startswith("QMPY "):
                _, major, minor, prefix = line.split(" ", 3)
                candidate = Path(prefix) / "bin" / f"python{major}.{minor}"
                if candidate.exists():
                    return candidate
    fallback = Path("/usr/bin/python3.11")
    if fallback.exists():
        return fallback
    sys.exit("error: cannot find Blender's Python (looked for blender and /usr/bin/python3.11)")


def build():
    setup()
    started = time.time()
    python = blender_python()
    cache = BUILD / "CMakeCache.txt"
    if not cache.exists() or f"Python_EXECUTABLE:FILEPATH={python}" not in cache.read_text():
        generator = ["-G", "Ninja"] if shutil.which("ninja") else []
        run(["cmake", "-S", ROOT, "-B", BUILD, *generator, "-DCMAKE_BUILD_TYPE=Release",
             f"-DPython_EXECUTABLE={python}"])
    run(["cmake", "--build", BUILD, "--parallel", str(os.cpu_count() or 2)])
    log(f"built in {time.time() - started:.0f} s: build/bin/quadmatch, dist/quadmatch.zip")


def test():
    build()
    run(["ctest", "--test-dir", BUILD, "--output-on-failure", "--timeout", "900"])


def blender_env(tmp):
    """Keep Blender off the user's real configuration."""
    env = dict(os.environ)
    for key, sub in (("HOME", "home"), ("BLENDER_USER_SCRIPTS", "scripts"), ("BLENDER_USER_CONFIG", "config"),
                     ("XDG_CONFIG_HOME", "xdg_config"), ("XDG_CACHE_HOME", "xdg_cache")):
        path = Path(tmp) / sub
        path.mkdir(parents=True, exist_ok=True)
        env[key] = str(path)
    return env


def demo():
    build()
    out = ROOT / "out" / "demo"
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="quadmatch-demo-") as tmp:
        run(["blender", "--background", "--factory-startup", "-noaudio", "--python-exit-code", "1",
             "--python", ROOT / "scripts" / "blender_demo.py", "--", ROOT / "dist" / "quadmatch.zip", out],
            env=blender_env(tmp))
    log(f"demo results in {out}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("command", choices=["setup", "build", "test", "demo"])
    args = parser.parse_args()
    try:
        {"setup": setup, "build": build, "test": test, "demo": demo}[args.command]()
    except subprocess.CalledProcessError as exc:
        sys.exit(f"error: command failed with exit code {exc.returncode}: {' '.join(map(str, exc.cmd))}")


if __name__ == "__main__":
    main()
