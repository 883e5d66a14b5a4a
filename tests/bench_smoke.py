"""Smoke test of bench/run.py: generate two small meshes with the CLI, run the corpus, alpha, cad,
pairs and matched sections on them into a temporary folder, and check the rendered tables (never touches bench/)."""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

cli, runner = sys.argv[1], sys.argv[2]
with tempfile.TemporaryDirectory() as tmp:
    meshes, out = Path(tmp) / "meshes", Path(tmp) / "out"
    meshes.mkdir()
    subprocess.run([cli, "generate", "cube", "-o", str(meshes / "cube.obj"), "--quads", "--resolution", "3"], check=True)
    subprocess.run([cli, "generate", "sphere", "-o", str(meshes / "sphere.obj"), "--resolution", "5"], check=True)
    common = ["--meshes", str(meshes), "--out", str(out), "--cli", cli, "--time-limit", "10"]
    subprocess.run([sys.executable, runner, "corpus", "--only", "cube.obj,sphere.obj", *common], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run([sys.executable, runner, "alpha", "--model", "sphere.obj", *common], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run([sys.executable, runner, "cad", "--only", "cube.obj", "--angles", "30,200", *common], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run([sys.executable, runner, "pairs", "--only", "sphere.obj", "--radius", "0.1", *common], check=True,
                   stdout=subprocess.DEVNULL)
    # A sphere under a paper model's name: its 8 singularities are fewer than the paper's 60, so the
    # curvature alignments are tried (no radius), and the closest count wins.
    obj = [line.split() for line in (meshes / "sphere.obj").read_text().splitlines()]
    points = [" ".join(t[1:4]) for t in obj if t and t[0] == "v"]
    faces = [[str(int(c.split("/")[0]) - 1) for c in t[1:]] for t in obj if t and t[0] == "f"]
    (meshes / "bunny.off").write_text(f"OFF\n{len(points)} {len(faces)} 0\n" + "\n".join(points) + "\n" +
                                      "\n".join(f"{len(f)} " + " ".join(f) for f in faces) + "\n")
    subprocess.run([sys.executable, runner, "matched", "--only", "bunny.off", *common], check=True,
                   stdout=subprocess.DEVNULL)
    results = json.loads((out / "results.json").read_text())
    matched = results["matched"]["rows"][0]
    tried = matched["tried"]
    assert len(tried) == 1 + 5 and tried[0][0] == "" and {t[0] for t in tried[1:]} == {"curvature-alignment"}, tried
    closest = min(abs(t[2] - 60) for t in tried if t[4])
    best = matched["matched"]
    assert best["valid"] and abs(best["singularities"] - 60) == closest, matched
    option = f"C {best['value']:g}" if best["knob"] else "defaults"
    pairs = results["pairs"]["rows"][0]
    assert pairs["model"] == "sphere.obj" and pairs["default"]["valid"] and pairs["cancelled"]["valid"], pairs
    cad = {r["angle"]: r for r in results["cad"]["rows"]}
    assert cad[30]["valid"] and cad[30]["patches"] == 6, cad
    assert cad[200]["exit"] == 2 and "sharp-angle" in cad[200]["error"], cad  # out of range: a clear input error
    rows = {r["model"]: r for r in results["corpus"]["rows"]}
    assert rows["cube.obj"]["face_type"] == "quad" and rows["cube.obj"]["base_complex"] == 6, rows["cube.obj"]
    assert rows["cube.obj"]["patches"] == 6 and rows["cube.obj"]["valid"], rows["cube.obj"]
    assert rows["sphere.obj"]["exit"] == 0 and rows["sphere.obj"]["patches"], rows["sphere.obj"]
    assert len(results["alpha"]["rows"]) == 7
    table = (out / "results.md").read_text()
    assert "| cube.obj | quad |" in table and "## Alpha sweep" in table, table
    assert "## CAD parts" in table and "| cube.obj | 6 (" in table, table
    assert "## Singularity pairs cancelled (`--dipole-radius 0.1`" in table and "| sphere.obj | 8 -> 8 |" in table, table
    assert "## The paper's models at the paper's singularity count" in table and f"| bunny.off | {option} | {best['singularities']} (60) |" in table, table
    assert (out / "results.csv").read_text().startswith("model,")
print("bench smoke: ok")
