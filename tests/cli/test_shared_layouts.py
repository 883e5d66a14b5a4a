"""Every mesh of ../shared/meshes that intake accepts, laid out by the CLI with its defaults: the issue's
"valid = true, zero non-quad patches, zero UV flips" on each, measured, not sampled. Two layouts run at a
time (the machine's two cores). Skipped, with a message, when the folder is absent.
Usage: test_shared_layouts.py CLI SHARED_MESHES_DIR"""

import json
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_cli import KNOWN_DEFECTIVE  # noqa: E402  (the meshes intake refuses, and why)

MESH_SUFFIXES = (".obj", ".off", ".ply", ".stl")


def lay_out(cli, path, folder):
    stats = Path(folder) / (path.name + ".json")
    start = time.monotonic()
    result = subprocess.run([cli, "layout", str(path), "--stats", str(stats)], capture_output=True, text=True,
                            timeout=600)
    seconds = time.monotonic() - start
    data = json.loads(stats.read_text()) if stats.exists() else {}
    return path.name, result, data, seconds


def problems_of(name, result, data, seconds):
    if result.returncode != 0:
        return [f"exit {result.returncode}: {result.stderr.strip()[-300:]}"]
    layout = data.get("layout") or {}
    found = []
    # The stats' total is the run's wall time: a remedy's discarded seconds had gone uncounted
    # (Sharp sphere at 30 degrees: 54 s of 70). The rest is starting and ending the process.
    total = (data.get("timings_s") or {}).get("total", 0.0)
    if seconds - total > 0.15 * seconds + 1.0:
        found.append(f"the stats' total is {total:.1f} s of a {seconds:.1f} s run")
    if not layout.get("valid"):
        found.append(f"not valid: {layout.get('invalid_because', '?')}")
    if layout.get("non_quad_patches", 1) != 0:
        found.append(f"{layout.get('non_quad_patches')} non-quad patches")
    if layout.get("uv_flipped", 1) != 0:
        found.append(f"{layout.get('uv_flipped')} flipped UV triangles")
    if not layout.get("patches"):
        found.append("no patches")
    return found


def main():
    cli, shared = sys.argv[1], Path(sys.argv[2])
    if not shared.is_dir():
        print(f"skipped: {shared} not present")
        return 0
    meshes = sorted(p for p in shared.iterdir() if p.suffix in MESH_SUFFIXES and p.name not in KNOWN_DEFECTIVE)
    failures = []
    with tempfile.TemporaryDirectory() as folder, ThreadPoolExecutor(max_workers=2) as pool:
        for name, result, data, seconds in pool.map(lambda p: lay_out(cli, p, folder), meshes):
            found = problems_of(name, result, data, seconds)
            layout = data.get("layout") or {}
            print(f"{name}: {layout.get('patches')} patches, {'valid' if not found else '; '.join(found)}, "
                  f"{seconds:.1f} s", flush=True)
            if found:
                failures.append(name)
    print(f"{len(meshes) - len(failures)} of {len(meshes)} shared meshes laid out valid, without non-quad patches "
          f"or flipped UVs")
    if failures:
        print("FAILED: " + ", ".join(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
