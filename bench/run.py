#!/usr/bin/env python3
"""Benchmark runner (standard library only): runs `quadmatch layout` over a folder of meshes and
writes bench/results.md and bench/results.csv with counts, quality and stage timings, with the
paper's values (Table 2) beside ours where the models correspond.

    python3 bench/run.py [--meshes ../shared/meshes] [--only a.off,b.obj] [--time-limit 30]
"""

import argparse
import csv
import json
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CLI = ROOT / "build" / "bin" / "quadmatch"
# Paper Table 2: singularities, |E_G|, |I|, avg separatrix length, patches, RSD %, P1 s, layout s.
PAPER = {
    "fertility_14k.obj": ("Fertility", 48, 1118, 18831, 80.33, 137, 15.84, 1.09, 2.54),
    "elk.off": ("Elk", 52, 1023, 14150, 95.04, 85, 15.21, 0.46, 1.91),
    "botijo.obj": ("Botijo", 74, 1736, 32192, 204.04, 163, 17.76, 0.64, 5.77),
    "rockerarm.obj": ("RockerArm", 30, 609, 9441, 127.49, 64, 18.65, 0.15, 5.13),
    "joint.obj": ("Joint", 24, 255, 6085, 55.96, 79, 7.32, 0.03, 0.61),
    "bumpy_sphere.off": ("Bumpy sphere", 150, 4194, 122991, 184.82, 480, 17.78, 2.71, 63.74),
    "casting.off": ("Casting", 100, 2683, 83489, 87.21, 235, 18.92, 1.89, 14.59),
    "hand_closed.obj": ("Hand", 38, 763, 20297, 84.36, 117, 18.26, 1.03, 14.64),
    "bunny.off": ("Bunny", 60, 1347, 23939, 119.52, 113, 14.95, 0.43, 8.48),
    "dragon.off": ("Dragon", 44, 1006, 22412, 283.81, 105, 14.15, 0.37, 23.30),
    "bimba.obj": ("Bimba", 76, 1944, 64551, 141.27, 231, 20.37, 1.95, 59.08),
}
COLUMNS = ["model", "triangles", "singularities", "E_G", "I", "avg_sep_len", "patches", "valid", "non_quad",
           "rsd_pct", "uv_flipped", "p1_s", "layout_s", "field_param_s", "total_s", "peak_mb", "exit"]


def run_one(mesh, time_limit):
    with tempfile.TemporaryDirectory() as tmp:
        stats_path = Path(tmp) / "stats.json"
        start = time.perf_counter()
        proc = subprocess.run([str(CLI), "layout", str(mesh), "--stats", str(stats_path), "--time-limit",
                               str(time_limit)], capture_output=True, text=True, timeout=1800)
        wall = time.perf_counter() - start
        if not stats_path.exists():
            return {"model": mesh.name, "exit": proc.returncode, "total_s": round(wall, 2)}
        d = json.loads(stats_path.read_text())
    t, g, m, lay = d["timings_s"], d.get("graph", {}), d.get("matching", {}), d.get("layout") or {}
    return {
        "model": mesh.name, "triangles": d["input"]["triangles"], "singularities": d.get("field", {}).get("count"),
        "E_G": g.get("edges"), "I": g.get("conflicts"), "avg_sep_len": round(g.get("avg_separatrix_length", 0), 1),
        "patches": lay.get("patches"), "valid": lay.get("valid"), "non_quad": lay.get("non_quad_patches"),
        "rsd_pct": round(lay.get("rsd_angles_percent", 0), 2), "uv_flipped": lay.get("uv_flipped"),
        "p1_s": round(t.get("matching", 0), 2),
        "layout_s": round(t.get("graph", 0) + t.get("conflicts", 0) + t.get("matching", 0) + t.get("layout", 0), 2),
        "field_param_s": round(t.get("field", 0) + t.get("parameterization", 0), 2),
        "total_s": round(t.get("total", wall), 2), "peak_mb": round(d.get("peak_memory_mb", 0)), "exit": proc.returncode,
    }


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--meshes", default=str(ROOT.parent / "shared" / "meshes"))
    parser.add_argument("--only", default="")
    parser.add_argument("--time-limit", type=float, default=30)
    args = parser.parse_args()
    folder = Path(args.meshes)
    meshes = sorted(p for p in folder.iterdir() if p.suffix in (".obj", ".off", ".ply", ".stl"))
    if args.only:
        wanted = set(args.only.split(","))
        meshes = [m for m in meshes if m.name in wanted]
    rows = []
    for mesh in meshes:
        row = run_one(mesh, args.time_limit)
        rows.append(row)
        print(json.dumps(row), flush=True)
    out = Path(__file__).resolve().parent
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.get(k, "") for k in COLUMNS})
    lines = ["# QuadMatch benchmark", "", f"`python3 bench/run.py` on {len(rows)} meshes, time limit "
             f"{args.time_limit:g} s per matching; paper values (Table 2) in parentheses where the model "
             "corresponds (resolutions may differ).", "", "| " + " | ".join(COLUMNS) + " |",
             "|" + "---|" * len(COLUMNS)]
    for row in rows:
        cells = []
        paper = PAPER.get(row["model"])
        for k in COLUMNS:
            value = row.get(k, "")
            if paper and k in ("singularities", "E_G", "I", "avg_sep_len", "patches", "rsd_pct", "p1_s", "layout_s"):
                idx = {"singularities": 1, "E_G": 2, "I": 3, "avg_sep_len": 4, "patches": 5, "rsd_pct": 6,
                       "p1_s": 7, "layout_s": 8}[k]
                value = f"{value} ({paper[idx]})"
            cells.append(str(value))
        lines.append("| " + " | ".join(cells) + " |")
    (out / "results.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
