#!/usr/bin/env python3
"""Benchmark runner (standard library only). Sections, each kept in bench/results.json and rendered
into bench/results.md (+ bench/results.csv for the corpus):

    python3 bench/run.py corpus     [--meshes DIR] [--only a.off,b.obj] [--time-limit 30]
    python3 bench/run.py scaling    [--model fertility_tri_10k.off] [--levels 4]
    python3 bench/run.py alpha      [--model bunny.off]
    python3 bench/run.py quadriflow [--only ...]      (Blender: QuadMatch and QuadriFlow in one process)
    python3 bench/run.py gallery                      (docs/gallery/*.png, headless Workbench)
    python3 bench/run.py cad        [--angles 30,45] [--run-timeout 60] [--jobs 2] [--only ...]
                                      (the CAD-like meshes with every edge above each angle marked sharp,
                                      as Blender's Select Sharp Edges does: how many get a valid layout)
    python3 bench/run.py targets    [--model fertility_14k.obj] [--repeat 7] [--cpu 1]
                                      (the issues' 100k-triangle targets: the model midpoint-subdivided
                                      once, every run pinned to one core; median and worst per stage)
    python3 bench/run.py pairs      [--radius 0.03] [--jobs 2] [--only ...]
                                      (every readable shared mesh with the defaults and with its close
                                      singularity pairs cancelled, --dipole-radius)
    python3 bench/run.py matched    [--radii 0.02,...] [--alignments 0.02,...] [--jobs 2] [--only ...]
                                      (the issue's nine paper models at the singularity count closest to
                                      the paper's fields': the paper's band there and with the defaults)
    python3 bench/run.py quadmesh   [--quad-size 1] [--jobs 2] [--only ...]
                                      (every readable shared mesh's quad mesh, --quads: its counts,
                                      topology against the input's, flaws, corner angles)
    python3 bench/run.py all

--cli PATH uses another quadmatch binary (default build/bin/quadmatch); --out DIR writes the
results elsewhere (the smoke test does). The paper's values (../shared/design/paper_results.md) are
shown beside ours where the models correspond.
"""

import argparse
import concurrent.futures
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "meshes"

# Paper Table 2: name, triangles, singularities, |E_G|, |I|, avg separatrix length, patches, RSD %, P1 s, layout s.
PAPER = {
    "fertility_14k.obj": ("Fertility", 27954, 48, 1118, 18831, 80.33, 137, 15.84, 1.09, 2.54),
    "elk.off": ("Elk", 18308, 52, 1023, 14150, 95.04, 85, 15.21, 0.46, 1.91),
    "botijo.obj": ("Botijo", 29994, 74, 1736, 32192, 204.04, 163, 17.76, 0.64, 5.77),
    "rockerarm.obj": ("RockerArm", 70318, 30, 609, 9441, 127.49, 64, 18.65, 0.15, 5.13),
    "joint.obj": ("Joint", 1784, 24, 255, 6085, 55.96, 79, 7.32, 0.03, 0.61),
    "bumpy_sphere.off": ("Bumpy sphere", 102996, 150, 4194, 122991, 184.82, 480, 17.78, 2.71, 63.74),
    "casting.off": ("Casting", 66914, 100, 2683, 83489, 87.21, 235, 18.92, 1.89, 14.59),
    "hand_closed.obj": ("Hand", 99999, 38, 763, 20297, 84.36, 117, 18.26, 1.03, 14.64),
    "bunny.off": ("Bunny", 69666, 60, 1347, 23939, 119.52, 113, 14.95, 0.43, 8.48),
    "dragon.off": ("Dragon", 102400, 44, 1006, 22412, 283.81, 105, 14.15, 0.37, 23.30),
    "bimba.obj": ("Bimba", 149524, 76, 1944, 64551, 141.27, 231, 20.37, 1.95, 59.08),
}
# Paper Table 1 (quad input): name, singularities, base complex patches, paper, SQD, GSO, RSD %, total s.
PAPER_QUAD = {
    "botijo_quad_miq.obj": ("Botijo", 74, 4957, 164, 460, 1034, 27.27, 1.14),
    "botijo_quad_qc.obj": ("Botijo", 74, 4957, 164, 460, 1034, 27.27, 1.14),
    "fertility_quad.off": ("Fertility", 48, 2271, 100, 253, 526, 28.37, 0.78),
    "fandisk_quads.off": ("Fandisk", 30, 408, 66, 88, 144, 16.26, 0.18),
    "fandisk_quad_qex.obj": ("Fandisk", 30, 408, 66, 88, 144, 16.26, 0.18),
}
PAPER_ALPHA = {0: (86, 27.50), 5: (113, 15.44), 10: (138, 12.67), 20: (187, 9.20), 50: (483, 4.71),
               100: (801, 4.55), 1000: (1292, 2.21)}
# The issue's quality target: at alpha 5 these models' patch counts within 0.7x-1.3x of the paper's.
BAND_MODELS = ["fertility_14k.obj", "rockerarm.obj", "botijo.obj", "elk.off", "bunny.off", "casting.off",
               "dragon.off", "bimba.obj", "joint.obj"]
BAND_OPTIONS = {"joint.obj": ["--sharp-angle", "60"]}  # as in the corpus table
DEFAULT_CORPUS = [
    "fertility_14k.obj", "elk.off", "botijo.obj", "rockerarm.obj", "joint.obj", "bumpy_sphere.off", "casting.off",
    "hand_closed.obj", "bunny.off", "dragon.off", "bimba.obj", "fandisk.off", "cup.off", "blade.off", "eight_5k.off",
    "kitten.off", "moai.obj", "spot.obj", "fertility_quad.off", "fandisk_quads.off", "fandisk_quad_qex.obj",
    "botijo_quad_miq.obj", "botijo_quad_qc.obj", "bunny_quad.obj", "spot_quad.obj", "horse_quad.obj",
    "armadillo_quad.obj", "dragon_quad.obj", "halftunnel_quad.off", "torus_quad.off",
    "double_torus_quaddominant.off",
]
# Paper 6, "Adding constraints": sharp-edge constraints are added on CAD models ("we did not add any
# sharp edge constraints for the Casting model"). Of Table 2's models Joint is such a part: its creases
# are marked sharp by angle, as a user marks a CAD part's in Blender (840 edges at 30, 45 or 60 degrees).
CORPUS_OPTIONS = {"joint.obj": ["--sharp-angle", "60"]}
# The shared meshes that are CAD parts (or CAD-like tessellations), for the sweep over sharp angles.
# The shared meshes intake refuses (non-manifold; tests/cli/test_cli.py's KNOWN_DEFECTIVE).
UNREADABLE = {"beetle_coarse.obj", "buddha.off"}
CAD_MESHES = [
    "abc_00000003.off", "abc_00000005.off", "abc_00000006.off", "abc_00000007.off", "abc_00000008.off",
    "abc_00000009.off", "anchor.off", "blade.off", "block.off", "chassis_upright.off", "couplingdown.off", "cup.off",
    "deckel.off", "fandisk.off", "fandisk_7k.off", "joint.obj", "joint_coarse.off", "mech_holes_shark.off",
    "modular_universal_joint.off", "part.off", "pinion.off", "rotor.off", "screwdriver.off", "sharp_sphere.off",
    "spool.off", "thingi_1146164.off", "turbine.off", "wheel.off",
]
# The issues' performance targets at 100k triangles (seconds, per stage of the stats' timings).
TARGETS = {"field": 0.5, "parameterization": 1.0, "total": 3.0}
LAYOUT_STAGE = ("graph", "conflicts", "separatrix_check", "matching", "layout")



def rsd_of(layout, digits):
    """The layout's corner-angle RSD rounded, or None where the stats hold none (null: no corner angle)."""
    value = layout.get("rsd_angles_percent", 0)
    return None if value is None else round(value, digits)

def layout_stage_seconds(t):
    """The layout stage's wall time: its own clock when the stats have it (its parts overlap)."""
    return t["layout_stage"] if "layout_stage" in t else sum(t.get(k, 0.0) for k in LAYOUT_STAGE)
COLUMNS = ["model", "face_type", "triangles", "singularities", "E_G", "I", "avg_sep_len", "base_complex", "patches",
           "valid", "non_quad", "rsd_pct", "distorted_corners", "uv_flipped", "uv_angle", "uv_area", "p1_s", "layout_s", "field_param_s",
           "total_s", "peak_mb", "throughput_x", "exit", "options"]
GALLERY = [  # file, title, extra CLI options, render options[, picture name (default: the file's stem)]
    ("fertility_14k.obj", "Fertility (organic, genus 4)", [], ["--yup", "--view", "20", "-60"]),
    ("fandisk.off", "Fandisk (CAD, sharp features by angle)", ["--sharp-angle", "30"], ["--view", "35", "-120"]),
    ("rockerarm.obj", "RockerArm (genus 1)", [], ["--view", "55", "30"]),
    ("bunny.off", "Bunny (with boundary holes)", [], ["--yup", "--view", "15", "-70"]),
    ("joint.obj", "Joint (CAD, sharp features by angle)", CORPUS_OPTIONS["joint.obj"], ["--view", "30", "40"]),
    ("cup.off", "Cup (with boundary)", [], ["--yup", "--view", "35", "30"]),
    ("fertility_quad.off", "Fertility, quad input (2271 base patches)", [], ["--yup", "--view", "20", "-60"]),
    ("fandisk_quads.off", "Fandisk, quad input (408 base patches)", [], ["--view", "35", "-120"]),
    ("botijo.obj", "Botijo (genus 5)", [], ["--view", "25", "40"]),
    ("halftunnel_quad.off", "Half tunnel, quad input with boundary", [], ["--view", "30", "40"]),
    ("armadillo.off", "Armadillo (a scan)", [], ["--yup", "--view", "10", "200"]),
    ("armadillo.off", "Armadillo, its close singularity pairs cancelled (--dipole-radius 0.03)",
     ["--dipole-radius", "0.03"], ["--yup", "--view", "10", "200"], "armadillo_pairs"),
    ("chassis_upright.off", "Chassis (CAD at 45 degrees; the creases at six notches' folded corners let go)",
     ["--sharp-angle", "45"], ["--view", "25", "35"], "chassis"),
]


class Bench:
    def __init__(self, args):
        self.cli = Path(args.cli) if args.cli else ROOT / "build" / "bin" / "quadmatch"
        self.out = Path(args.out) if args.out else ROOT / "bench"
        self.out.mkdir(parents=True, exist_ok=True)
        self.meshes = Path(args.meshes)
        self.time_limit = args.time_limit
        self.zip = Path(args.zip) if args.zip else ROOT / "dist" / "quadmatch.zip"
        self.store = self.out / "results.json"
        self.results = json.loads(self.store.read_text()) if self.store.exists() else {}
        if not self.cli.exists():
            sys.exit(f"error: {self.cli} not found: run 'python3 build_addon.py build' first")

    def save(self):
        self.store.write_text(json.dumps(self.results, indent=1))
        render(self.results, self.out)

    def layout(self, mesh, extra=(), output=None, curves=None, prefix=(), timeout=3600):
        """One CLI run; returns (stats dict or None, exit code, wall seconds, last stderr line); exit
        code 124 when it ran past `timeout` seconds."""
        with tempfile.TemporaryDirectory() as tmp:
            stats_path = Path(tmp) / "stats.json"
            cmd = [*prefix, str(self.cli), "layout", str(mesh), "--stats", str(stats_path), "--time-limit",
                   str(self.time_limit), *extra]
            if output:
                cmd += ["-o", str(output)]
            if curves:
                cmd += ["--curves", str(curves)]
            start = time.perf_counter()
            try:
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
                code, error = proc.returncode, (proc.stderr.strip().splitlines() or [""])[-1]
            except subprocess.TimeoutExpired:
                code, error = 124, f"ran past {timeout:g} s"
            wall = time.perf_counter() - start
            stats = json.loads(stats_path.read_text()) if stats_path.exists() else None
            return stats, code, wall, error

    def readable_meshes(self):
        """The shared meshes the intake takes, by name."""
        return sorted(p.name for p in self.meshes.iterdir()
                      if p.suffix in (".obj", ".off", ".ply", ".stl") and p.name not in UNREADABLE)

    # --- sections -------------------------------------------------------------------------------
    def corpus(self, only):
        names = only or [n for n in DEFAULT_CORPUS if (self.meshes / n).exists()]
        rows = []
        for name in names:
            options = CORPUS_OPTIONS.get(name, [])
            stats, code, wall, _ = self.layout(self.meshes / name, extra=options)
            row = corpus_row(name, stats, code, wall)
            row["options"] = " ".join(options)
            rows.append(row)
            print(json.dumps(row), flush=True)
        self.results["corpus"] = {"time_limit": self.time_limit, "rows": rows}
        with open(self.out / "results.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=COLUMNS)
            writer.writeheader()
            for row in rows:
                writer.writerow({k: row.get(k, "") for k in COLUMNS})
        self.save()

    def cad(self, only, angles, run_timeout, jobs):
        names = only or [n for n in CAD_MESHES if (self.meshes / n).exists()]
        tasks = [(name, angle) for angle in angles for name in names]

        def run(task):
            name, angle = task
            stats, code, wall, error = self.layout(self.meshes / name, ["--sharp-angle", f"{angle:g}"],
                                                   timeout=run_timeout)
            lay = (stats or {}).get("layout") or {}
            inp = (stats or {}).get("input") or {}
            return {"model": name, "angle": angle, "exit": code, "wall_s": round(wall, 1),
                    "patches": lay.get("patches"), "valid": bool(lay.get("valid")),
                    "rsd_pct": rsd_of(lay, 1) if lay else None,
                    "feature_split_edges": inp.get("feature_split_edges"),
                    "region_split_edges": inp.get("region_split_edges"),
                    "error": "" if lay.get("valid") else
                    f"not valid: {lay.get('non_quad_patches')} of {lay.get('patches')} patches not quads" if lay else
                    error[:160]}

        rows = []
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            for row in pool.map(run, tasks):
                rows.append(row)
                print(json.dumps(row), flush=True)
        previous = self.results.get("cad")
        if only and previous and previous["angles"] == angles:  # re-ran some: the others' rows stay
            fresh = {(r["model"], r["angle"]): r for r in rows}
            rows = [fresh.pop((r["model"], r["angle"]), r) for r in previous["rows"]] + list(fresh.values())
        self.results["cad"] = {"time_limit": self.time_limit, "run_timeout": run_timeout, "jobs": jobs,
                               "angles": angles, "rows": rows}
        self.save()

    def pairs(self, only, radius, jobs):
        """Every readable shared mesh with the defaults and with --dipole-radius `radius`."""
        names = only or self.readable_meshes()

        def run(task):
            name, extra = task
            stats, code, wall, error = self.layout(self.meshes / name, extra)
            row = layout_summary(stats, code, wall, error)
            field = (stats or {}).get("field") or {}
            row.update(pairs=field.get("cancelled_dipoles", 0) + field.get("smoothed_copy_cancelled_dipoles", 0),
                       kept_pairs=field.get("pairs_kept_kept", False))
            return row

        tasks = [(n, extra) for n in names for extra in ([], ["--dipole-radius", f"{radius:g}"])]
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            runs = list(pool.map(run, tasks))
        rows = []
        for k, name in enumerate(names):
            row = {"model": name, "default": runs[2 * k], "cancelled": runs[2 * k + 1]}
            rows.append(row)
            print(json.dumps(row), flush=True)
        self.results["pairs"] = {"time_limit": self.time_limit, "radius": radius, "rows": rows}
        self.save()

    def quadmesh(self, only, quad_size, jobs):
        """Every readable shared mesh's quad mesh (--quads at `quad_size`): counts, whether its Euler
        characteristic and boundary are the input's, its flaws and corner angles."""
        names = only or self.readable_meshes()

        def run(name):
            with tempfile.TemporaryDirectory() as tmp:
                stats, code, wall, error = self.layout(self.meshes / name, ["--quads", str(Path(tmp) / "quads.obj"),
                                                                            "--quad-size", f"{quad_size:g}"])
            lay, quads, inp = ((stats or {}).get(k) or {} for k in ("layout", "quad_mesh", "input"))
            row = {"model": name, "patches": lay.get("patches"), "valid": bool(lay.get("valid")), "exit": code,
                   "singularities": ((stats or {}).get("field") or {}).get("count")}
            if quads:
                row.update({k: quads[k] for k in ("quads", "vertices", "irregular_vertices", "non_manifold_edges",
                                                   "degenerate_quads", "flipped_quads", "points_not_covered")})
                row.update(topology=quads["euler_characteristic"] == inp.get("euler_characteristic") and
                           (quads["boundary_edges"] > 0) == (inp.get("boundary_edges", 0) > 0),
                           angle_mean=round(quads["angle_deviation_deg"]["mean"], 1),
                           angle_p95=round(quads["angle_deviation_deg"]["p95"], 1),
                           min_angle=round(quads["min_angle_deg"], 1), time_s=round(quads["time_s"], 3))
            return row

        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            rows = list(pool.map(run, names))
        for row in rows:
            print(json.dumps(row), flush=True)
        self.results["quadmesh"] = {"time_limit": self.time_limit, "quad_size": quad_size, "rows": rows}
        self.save()

    def matched(self, only, radii, alignments, jobs):
        """The issue's nine paper models at the singularity count closest to the paper's. The paper
        takes its cross field as an input (its fields have e.g. 44 singularities on Dragon, against 228
        from our defaults on the shared mesh), so its patch counts are those of its fields. Where the
        defaults give more singularities than the paper's field, --dipole-radius over `radii` (fewer
        singularities); where they give fewer, --curvature-alignment over `alignments` (the field
        follows more of the curvature: more singularities). The valid layout whose count is closest to
        the paper's is kept, the defaults among them (ties: the defaults, then the smaller value)."""
        names = only or [n for n in BAND_MODELS if (self.meshes / n).exists()]

        def run(task):
            name, knob, value = task
            extra = list(BAND_OPTIONS.get(name, [])) + ([f"--{knob}", f"{value:g}"] if knob else [])
            stats, code, wall, error = self.layout(self.meshes / name, extra)
            return {"model": name, "knob": knob, "value": value, **layout_summary(stats, code, wall, error)}

        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            defaults = list(pool.map(run, [(n, "", 0) for n in names]))
            tasks = []
            for d in defaults:
                count, paper = d["singularities"] or 0, PAPER[d["model"]][2]
                if count > paper:
                    tasks += [(d["model"], "dipole-radius", r) for r in radii]
                elif count < paper:
                    tasks += [(d["model"], "curvature-alignment", c) for c in alignments]
            tried = list(pool.map(run, tasks))
        rows = []
        for d in defaults:
            paper = PAPER[d["model"]][2]
            candidates = [d] + [t for t in tried if t["model"] == d["model"]]
            valid = [c for c in candidates if c["valid"]] or [d]
            best = min(valid, key=lambda c: (abs((c["singularities"] or 0) - paper), bool(c["knob"]), c["value"]))
            row = {"model": d["model"], "default": d, "matched": best,
                   "tried": [(c["knob"], c["value"], c["singularities"], c["patches"], c["valid"], c["rsd_pct"])
                             for c in candidates]}
            rows.append(row)
            print(json.dumps(row), flush=True)
        self.results["matched"] = {"time_limit": self.time_limit, "radii": radii, "alignments": alignments,
                                   "rows": rows}
        self.save()

    def scaling(self, model, levels):
        base = self.meshes / model
        if not base.exists():
            sys.exit(f"error: {base} not found")
        rows = []
        with tempfile.TemporaryDirectory() as tmp:
            vertices, faces = read_off_or_obj(base)
            for level in range(levels):
                path = Path(tmp) / f"level{level}.off"
                write_off(path, vertices, faces)
                stats, code, wall, _ = self.layout(path)
                t = (stats or {}).get("timings_s", {})
                row = {"level": level, "triangles": len(faces), "exit": code, "wall_s": round(wall, 2),
                       "peak_mb": round((stats or {}).get("peak_memory_mb", 0)),
                       "patches": ((stats or {}).get("layout") or {}).get("patches"),
                       "valid": ((stats or {}).get("layout") or {}).get("valid")}
                for stage in ("read", "field", "parameterization", "graph", "conflicts", "separatrix_check",
                              "matching", "layout", "total"):
                    row[stage] = round(t.get(stage, 0.0), 3)
                rows.append(row)
                print(json.dumps(row), flush=True)
                if level + 1 < levels:
                    vertices, faces = subdivide(vertices, faces)
        exponents = {}
        for stage in ("field", "parameterization", "graph", "matching", "layout", "total", "peak_mb"):
            xs = [math.log(r["triangles"]) for r in rows if r.get(stage, 0) > 0]
            ys = [math.log(r[stage]) for r in rows if r.get(stage, 0) > 0]
            if len(xs) >= 2:
                exponents[stage] = round(fit_slope(xs, ys), 2)
        self.results["scaling"] = {"model": model, "rows": rows, "exponents": exponents}
        self.save()

    def targets(self, model, repeat, cpu):
        base = self.meshes / model
        if not base.exists():
            sys.exit(f"error: {base} not found")
        runs = []
        with tempfile.TemporaryDirectory() as tmp:
            vertices, faces = subdivide(*read_off_or_obj(base))
            path = Path(tmp) / "target.off"
            write_off(path, vertices, faces)
            output = Path(tmp) / "layout.obj"
            pin = ["taskset", "-c", str(cpu)] if shutil.which("taskset") else []
            for _ in range(repeat):
                stats, code, wall, _ = self.layout(path, output=output, prefix=pin)
                t = (stats or {}).get("timings_s", {})
                run = {stage: round(t.get(stage, 0.0), 3) for stage in TARGETS}
                run["layout_stage"] = round(layout_stage_seconds(t), 3)
                run.update({"wall": round(wall, 3), "exit": code,
                            "patches": ((stats or {}).get("layout") or {}).get("patches"),
                            "valid": ((stats or {}).get("layout") or {}).get("valid")})
                runs.append(run)
                print(json.dumps(run), flush=True)
        summary = {}
        for stage in list(TARGETS) + ["layout_stage", "wall"]:
            values = sorted(r[stage] for r in runs)
            summary[stage] = {"median": values[len(values) // 2], "worst": values[-1]}
        self.results["targets"] = {"model": model, "triangles": len(faces), "cpu": cpu, "repeat": repeat,
                                   "runs": runs, "summary": summary}
        self.save()

    def alpha(self, model):
        rows = []
        for alpha in sorted(PAPER_ALPHA):
            stats, code, wall, _ = self.layout(self.meshes / model, ["--alpha", str(alpha)])
            lay = (stats or {}).get("layout") or {}
            rows.append({"alpha": alpha, "patches": lay.get("patches"), "valid": lay.get("valid"),
                         "rsd_pct": rsd_of(lay, 2), "exit": code,
                         "matching_s": round((stats or {}).get("timings_s", {}).get("matching", 0), 2)})
            print(json.dumps(rows[-1]), flush=True)
        self.results["alpha"] = {"model": model, "rows": rows}
        self.save()

    def quadriflow(self, only):
        blender = shutil.which("blender")
        if not blender:
            sys.exit("error: blender not found (run 'python3 build_addon.py setup')")
        names = only or ["joint.obj", "fertility_14k.obj", "rockerarm.obj", "bunny.off", "fandisk.off",
                         "elk.off", "cup.off"]
        names = [n for n in names if (self.meshes / n).exists()]
        with tempfile.TemporaryDirectory() as tmp:
            env = {k: v for k, v in os.environ.items() if not k.startswith(("PYENV", "VIRTUAL_ENV", "PYTHON"))}
            env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if ".pyenv" not in p)
            env["HOME"] = tmp
            result_path = Path(tmp) / "compare.json"
            cmd = [blender, "--background", "--factory-startup", "-noaudio", "--python-exit-code", "1", "--python",
                   str(ROOT / "bench" / "blender_compare.py"), "--", str(self.zip),
                   str(result_path), str(self.time_limit), *[str(self.meshes / n) for n in names]]
            subprocess.run(cmd, env=env, check=True, timeout=7200, stdout=subprocess.DEVNULL)
            rows = json.loads(result_path.read_text())
        self.results["quadriflow"] = {"rows": rows}
        self.save()

    def gallery(self):
        blender = shutil.which("blender")
        folder = ROOT / "docs" / "gallery" if self.out == ROOT / "bench" else self.out / "gallery"
        folder.mkdir(parents=True, exist_ok=True)
        entries = []
        with tempfile.TemporaryDirectory() as tmp:
            for name, title, extra, view, *picture in GALLERY:
                if not (self.meshes / name).exists():
                    continue
                layout_obj, curves = Path(tmp) / "layout.obj", Path(tmp) / "curves.obj"
                stats, code, _, _ = self.layout(self.meshes / name, extra, output=layout_obj, curves=curves)
                if code != 0 or not layout_obj.exists():
                    print(f"skip {name}: exit {code}")
                    continue
                stats_path = Path(tmp) / "stats.json"
                stats_path.write_text(json.dumps(stats))
                png = folder / ((picture[0] if picture else Path(name).stem) + ".png")
                env = {k: v for k, v in os.environ.items() if not k.startswith(("PYENV", "VIRTUAL_ENV"))}
                env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if ".pyenv" not in p)
                subprocess.run([blender, "--background", "--factory-startup", "-noaudio", "--python",
                                str(ROOT / "scripts" / "render_layout.py"), "--", str(layout_obj), str(png),
                                "--curves", str(curves), "--stats", str(stats_path), "--size", "640", *view],
                               env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                lay = stats.get("layout") or {}
                entries.append({"file": png.name, "title": title, "patches": lay.get("patches"),
                                "valid": lay.get("valid"), "rsd": rsd_of(lay, 1),
                                "singularities": stats.get("field", {}).get("count")})
                print(json.dumps(entries[-1]), flush=True)
        self.results["gallery"] = {"entries": entries}
        self.save()


# --- helpers ------------------------------------------------------------------------------------
def corpus_row(name, d, code, wall):
    if d is None:
        return {"model": name, "exit": code, "total_s": round(wall, 2)}
    t, g, lay = d["timings_s"], d.get("graph", {}), d.get("layout") or {}
    layout_s = layout_stage_seconds(t)
    row = {
        "model": name, "face_type": d["input"]["face_type"], "triangles": d["input"]["triangles"],
        "singularities": d.get("field", {}).get("count"), "E_G": g.get("edges"), "I": g.get("conflicts"),
        "avg_sep_len": round(g.get("avg_separatrix_length", 0), 1),
        "base_complex": (d.get("quad") or {}).get("base_complex_patches"),
        "patches": lay.get("patches"), "valid": lay.get("valid"), "non_quad": lay.get("non_quad_patches"),
        "rsd_pct": rsd_of(lay, 2), "distorted_corners": lay.get("distorted_corners"),
        "uv_flipped": lay.get("uv_flipped"),
        "uv_angle": round((lay.get("uv_angle_distortion") or {}).get("mean", 0), 2),
        "uv_area": round((lay.get("uv_area_distortion") or {}).get("mean", 0), 2),
        "p1_s": round(t.get("matching", 0), 3), "layout_s": round(layout_s, 3),
        "field_param_s": round(t.get("field", 0) + t.get("parameterization", 0), 3),
        "total_s": round(t.get("total", wall), 3), "peak_mb": round(d.get("peak_memory_mb", 0)), "exit": code,
    }
    paper = PAPER.get(name)
    if paper and layout_s > 0:  # triangles per second of layout time, ours over theirs
        row["throughput_x"] = round((row["triangles"] / layout_s) / (paper[1] / paper[9]), 1)
    return row


def read_off_or_obj(path):
    text = path.read_text().split("\n")
    vertices, faces = [], []
    if path.suffix == ".off":
        tokens = " ".join(line.split("#")[0] for line in text).split()
        assert tokens[0].upper().endswith("OFF")
        nv, nf = int(tokens[1]), int(tokens[2])
        k = 4
        for _ in range(nv):
            vertices.append(tuple(float(x) for x in tokens[k:k + 3]))
            k += 3
        for _ in range(nf):
            n = int(tokens[k])
            poly = [int(x) for x in tokens[k + 1:k + 1 + n]]
            k += 1 + n
            faces.extend([poly[0], poly[i], poly[i + 1]] for i in range(1, n - 1))
    else:
        for line in text:
            parts = line.split()
            if parts and parts[0] == "v":
                vertices.append(tuple(float(x) for x in parts[1:4]))
            elif parts and parts[0] == "f":
                poly = [int(p.split("/")[0]) - 1 for p in parts[1:]]
                faces.extend([poly[0], poly[i], poly[i + 1]] for i in range(1, len(poly) - 1))
    return vertices, faces


def write_off(path, vertices, faces):
    with open(path, "w") as f:
        f.write(f"OFF\n{len(vertices)} {len(faces)} 0\n")
        f.writelines(f"{x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in vertices)
        f.writelines(f"3 {a} {b} {c}\n" for a, b, c in faces)


def subdivide(vertices, faces):
    """Midpoint 1-to-4 split (the shape stays the same; 4x the triangles)."""
    vertices = list(vertices)
    midpoint = {}

    def mid(a, b):
        key = (a, b) if a < b else (b, a)
        if key not in midpoint:
            pa, pb = vertices[a], vertices[b]
            vertices.append(((pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2, (pa[2] + pb[2]) / 2))
            midpoint[key] = len(vertices) - 1
        return midpoint[key]

    out = []
    for a, b, c in faces:
        ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
        out += [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
    return vertices, out


def fit_slope(xs, ys):
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    den = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / den if den else 0.0


def cell(value, paper=None):
    text = "" if value is None else str(value)
    return f"{text} ({paper})" if paper is not None else text


def layout_summary(stats, code, wall, error):
    """A run's singularities, patches, validity (no flipped UVs either), RSD, UV angle distortion,
    exit code, wall seconds and error: the rows of the pairs and matched sections."""
    lay, field = (stats or {}).get("layout") or {}, (stats or {}).get("field") or {}
    return {"singularities": field.get("count"), "patches": lay.get("patches"),
            "valid": bool(lay.get("valid")) and lay.get("uv_flipped") == 0, "exit": code,
            "rsd_pct": rsd_of(lay, 1) if lay else None,
            "uv_angle": round((lay.get("uv_angle_distortion") or {}).get("mean", 0), 2) if lay else None,
            "wall_s": round(wall, 1), "error": "" if lay else error[:160]}


def table_section(title, intro, columns):
    """The lines that open a section of results.md: its heading, what it shows, a table's header."""
    return [f"## {title}", "", intro, "", "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]


def render(results, out):
    lines = ["# QuadMatch benchmark", "",
             "Made by `python3 bench/run.py all` (sections can be re-run one by one). Machine: 2 cores, Debian 12; "
             "the paper: Java + CPLEX on a Core i7-2720. Paper values in parentheses where the model corresponds "
             "(resolutions differ except Fertility, so compare counts and per-triangle throughput, not raw "
             "times). *layout_s* = the wall time of graph + conflicts + candidate check + matching + layout "
             "(the check runs beside the first matching solve), the paper's \"Layout\" column; *uv_angle*, *uv_area* = the per-patch UVs' area-weighted mean angle and area distortion against each patch's own rectangle (stats layout.uv_angle_distortion, uv_area_distortion; 1 = none); *throughput_x* = our triangles per layout-second over the paper's; *options* = the row's CLI options (Joint: its creases marked sharp by angle, as the paper does on CAD models).", ""]
    corpus = results.get("corpus")
    if corpus:
        rows = corpus["rows"]
        lines += [f"## Corpus (matching time limit {corpus['time_limit']:g} s)", "",
                  "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
        paper_index = {"singularities": 2, "E_G": 3, "I": 4, "avg_sep_len": 5, "patches": 6, "rsd_pct": 7,
                       "p1_s": 8, "layout_s": 9}
        quad_index = {"singularities": 1, "base_complex": 2, "patches": 3, "rsd_pct": 6, "total_s": 7}
        for row in rows:
            paper, quad = PAPER.get(row["model"]), PAPER_QUAD.get(row["model"])
            cells = []
            for k in COLUMNS:
                ref = None
                if paper and k in paper_index:
                    ref = paper[paper_index[k]]
                elif quad and k in quad_index:
                    ref = quad[quad_index[k]]
                cells.append(cell(row.get(k), ref))
            lines.append("| " + " | ".join(cells) + " |")
        valid = sum(1 for r in rows if r.get("valid"))
        lines += ["", f"Valid layouts: {valid} of {len(rows)}.", ""]
        quads = [r for r in rows if r["model"] in PAPER_QUAD]
        if quads:
            lines += ["### Quad input against the paper's Table 1", "",
                      "| model | base complex (paper) | QuadMatch | paper | SQD | GSO | total s (paper) |",
                      "|---|---|---|---|---|---|---|"]
            for r in quads:
                q = PAPER_QUAD[r["model"]]
                lines.append(f"| {r['model']} | {r.get('base_complex')} ({q[2]}) | {r.get('patches')}"
                             f"{'' if r.get('valid') else ' (not valid)'} | {q[3]} | {q[4]} | {q[5]} | "
                             f"{r.get('total_s')} ({q[7]}) |")
            lines.append("")
    qf = results.get("quadriflow")
    if qf:
        lines += ["## Against Blender's QuadriFlow (same Blender process, headless)", "",
                  "QuadriFlow (`bpy.ops.object.quadriflow_remesh`, target 1000 faces) makes a quad *mesh*; "
                  "QuadMatch makes a coarse patch *layout* on the original mesh (operator with default options, "
                  "result into a new object). Times are wall-clock inside Blender.", "",
                  "| model | triangles | QuadMatch s | patches | valid | QuadriFlow s | QuadriFlow faces | "
                  "QuadriFlow / QuadMatch time |", "|---|---|---|---|---|---|---|---|"]
        for r in qf["rows"]:
            ratio = (round(r["quadriflow_s"] / r["quadmatch_s"], 2)
                     if r.get("quadriflow_s") and r.get("quadmatch_s") else "")
            lines.append(f"| {r['model']} | {r.get('triangles')} | {r.get('quadmatch_s')} | {r.get('patches')} | "
                         f"{r.get('valid')} | {r.get('quadriflow_s')} | {r.get('quadriflow_faces')} | {ratio} |")
        lines.append("")
    sc = results.get("scaling")
    if sc:
        stages = ["field", "parameterization", "graph", "conflicts", "separatrix_check", "matching", "layout",
                  "total"]
        lines += [f"## Scaling ({sc['model']}, midpoint-subdivided: same shape, 4x triangles per level)", "",
                  "| triangles | " + " | ".join(f"{s} s" for s in stages) + " | peak MB | patches | valid | exit |",
                  "|" + "---|" * (len(stages) + 5)]
        for r in sc["rows"]:
            lines.append(f"| {r['triangles']} | " + " | ".join(str(r.get(s)) for s in stages) +
                         f" | {r.get('peak_mb')} | {r.get('patches')} | {r.get('valid')} | {r.get('exit')} |")
        lines += ["", "Growth exponents (time ~ triangles^k, least squares over the levels): " +
                  ", ".join(f"{k} {v}" for k, v in sc["exponents"].items()) + ".", ""]
    tg = results.get("targets")
    if tg:
        lines += [f"## 100k-triangle targets ({tg['model']} midpoint-subdivided once: {tg['triangles']} triangles; "
                  f"{tg['repeat']} runs pinned to core {tg['cpu']}, file to OBJ)", "",
                  "| stage | target s | median s | worst s |", "|---|---|---|---|"]
        for stage, entry in tg["summary"].items():
            lines.append(f"| {stage} | {TARGETS.get(stage, '')} | {entry['median']} | {entry['worst']} |")
        lines.append("")
    al = results.get("alpha")
    if al:
        lines += [f"## Alpha sweep ({al['model']}; the paper's Figure 9 in parentheses)", "",
                  "| alpha | patches | RSD % | valid | matching s |", "|---|---|---|---|---|"]
        for r in al["rows"]:
            p = PAPER_ALPHA.get(r["alpha"], (None, None))
            lines.append(f"| {r['alpha']} | {cell(r['patches'], p[0])} | {cell(r['rsd_pct'], p[1])} | "
                         f"{r['valid']} | {r['matching_s']} |")
        lines.append("")
    cad = results.get("cad")
    if cad:
        angles = cad["angles"]
        lines += table_section(
            f"CAD parts with every edge above an angle marked sharp (matching limit {cad['time_limit']:g} s, "
            f"{cad['run_timeout']:g} s per run, {cad['jobs']} runs at a time)",
            "Patches (RSD %) of valid layouts; otherwise why not. As a user gets them with Blender's Select "
            "Sharp Edges at that angle, or the add-on's Auto-sharp angle.",
            ["model"] + [f"{a:g} degrees" for a in angles])
        by = {(r["model"], r["angle"]): r for r in cad["rows"]}
        for name in dict.fromkeys(r["model"] for r in cad["rows"]):
            cells = []
            for a in angles:
                r = by.get((name, a))
                if not r:
                    cells.append("")
                elif r["valid"]:
                    cells.append(f"{r['patches']} ({r['rsd_pct']}), {r['wall_s']} s")
                else:
                    cells.append(f"exit {r['exit']}: {r['error'].replace('|', '/')[:90]}")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        counts = ", ".join(f"{sum(1 for r in cad['rows'] if r['angle'] == a and r['valid'])} of "
                           f"{sum(1 for r in cad['rows'] if r['angle'] == a)} at {a:g} degrees" for a in angles)
        lines += ["", f"Valid layouts: {counts}.", ""]
    pa = results.get("pairs")
    if pa:
        rows = pa["rows"]
        lines += table_section(
            f"Singularity pairs cancelled (`--dipole-radius {pa['radius']:g}`, matching limit {pa['time_limit']:g} s)",
            "Every readable shared mesh with the defaults and with the option. *pairs* = close pairs of "
            "opposite singularities cancelled (in the field and in its smoothed copy's); *kept* = the "
            "layout with them cancelled was not valid, so the run with them kept was taken.",
            ["model", "singularities", "patches", "valid", "RSD %", "UV angle", "pairs", "kept", "s"])

        def pair(r, key):
            return f"{r['default'].get(key)} -> {r['cancelled'].get(key)}"

        for r in rows:
            c = r["cancelled"]
            lines.append(f"| {r['model']} | {pair(r, 'singularities')} | {pair(r, 'patches')} | {pair(r, 'valid')} | "
                         f"{pair(r, 'rsd_pct')} | {pair(r, 'uv_angle')} | {c.get('pairs')} | "
                         f"{'yes' if c.get('kept_pairs') else ''} | {pair(r, 'wall_s')} |")
        both = [r for r in rows if r["default"].get("patches") and r["cancelled"].get("patches")]
        fewer = sum(1 for r in both if r["cancelled"]["patches"] < r["default"]["patches"])
        more = sum(1 for r in both if r["cancelled"]["patches"] > r["default"]["patches"])
        lines += ["", f"Fewer patches on {fewer} meshes, more on {more}, the same on {len(both) - fewer - more}; "
                      f"{sum(r['default']['patches'] for r in both)} -> {sum(r['cancelled']['patches'] for r in both)} "
                      f"patches in all; valid {sum(1 for r in rows if r['default'].get('valid'))} -> "
                      f"{sum(1 for r in rows if r['cancelled'].get('valid'))} of {len(rows)}.", ""]
    ma = results.get("matched")
    if ma:
        lines += table_section(
            f"The paper's models at the paper's singularity count (matching limit {ma['time_limit']:g} s)",
            "The paper takes its cross field as an input, so its patch counts are those of its fields' "
            "singularities. Where our defaults give more singularities than the paper's field, the layout "
            f"with `--dipole-radius` R (R in {', '.join(f'{r:g}' for r in ma['radii'])}) whose count is "
            "closest to the paper's is shown; where they give fewer, the one with `--curvature-alignment` C "
            f"(C in {', '.join(f'{c:g}' for c in ma.get('alignments', []))}; the default is 0.01), whose field "
            "follows more of the curvature (valid layouts only; ties: the defaults, then the smaller value). "
            "*in band* = patches within 0.7x-1.3x of the paper's and RSD at most 3 points above it.",
            ["model", "option", "singularities (paper)", "patches (paper)", "x paper", "RSD % (paper)", "in band",
             "UV angle", "defaults: singularities, patches, in band"])

        def in_band(r, paper):
            return bool(r.get("valid") and r.get("patches") and 0.7 <= r["patches"] / paper[6] <= 1.3
                        and r["rsd_pct"] <= paper[7] + 3)

        for r in ma["rows"]:
            m, d, paper = r["matched"], r["default"], PAPER[r["model"]]
            ratio = round(m["patches"] / paper[6], 2) if m.get("patches") else ""
            knob = {"dipole-radius": "R", "curvature-alignment": "C"}.get(m.get("knob"), "")
            option = f"{knob} {m['value']:g}" if knob else "defaults"
            lines.append(f"| {r['model']} | {option} | {m['singularities']} ({paper[2]}) | "
                         f"{m['patches']} ({paper[6]}) | {ratio} | {m['rsd_pct']} ({paper[7]}) | "
                         f"{'yes' if in_band(m, paper) else 'no'} | {m['uv_angle']} | "
                         f"{d['singularities']}, {d['patches']}, {'yes' if in_band(d, paper) else 'no'} |")
        band = sum(in_band(r["matched"], PAPER[r["model"]]) for r in ma["rows"])
        band0 = sum(in_band(r["default"], PAPER[r["model"]]) for r in ma["rows"])
        lines += ["", f"In the band: {band} of {len(ma['rows'])} at the paper's singularity count, "
                      f"{band0} with the defaults.", ""]
    qm = results.get("quadmesh")
    if qm:
        lines += table_section(
            f"Quad meshes (`--quads`, quad size {qm['quad_size']:g}, matching limit {qm['time_limit']:g} s)",
            "Each valid layout made into a quad mesh, every patch a grid of quads (README, \"Quad mesh\"). "
            "*topology* = its Euler characteristic and boundary are the input's; *irregular* = inner vertices "
            "of valence other than 4; *angle* = mean and p95 of |corner angle - 90| degrees, and the smallest.",
            ["model", "patches", "singularities", "quads", "vertices", "irregular", "topology", "non-manifold edges",
             "degenerate", "flipped", "angle mean / p95 / min", "s"])
        made = [r for r in qm["rows"] if r.get("quads") is not None]
        for r in made:
            lines.append(f"| {r['model']} | {r['patches']} | {r['singularities']} | {r['quads']} | {r['vertices']} | "
                         f"{r['irregular_vertices']} | {r['topology']} | {r['non_manifold_edges']} | "
                         f"{r['degenerate_quads']} | {r['flipped_quads']} | {r['angle_mean']} / {r['angle_p95']} / "
                         f"{r['min_angle']} | {r['time_s']} |")
        flawless = sum(r["topology"] and not (r["non_manifold_edges"] or r["degenerate_quads"] or r["flipped_quads"])
                       for r in made)
        missing = " (the others' layouts are not valid)" if len(made) < len(qm["rows"]) else ""
        lines += ["", f"Quad meshes: {len(made)} of {len(qm['rows'])} meshes{missing}; "
                      f"{sum(r['topology'] for r in made)} with the input's topology, {flawless} without any flaw; "
                      f"{sum(r['quads'] for r in made)} quads in all.", ""]
    ga = results.get("gallery")
    if ga:
        lines += ["## Gallery", "", "Pictures in `docs/gallery/` (made by `python3 bench/run.py gallery`).", ""]
        for e in ga["entries"]:
            lines.append(f"- {e['title']}: {e['patches']} patches, {e['singularities']} singularities, "
                         f"RSD {e['rsd']} %, valid {e['valid']} (`{e['file']}`)")
        lines.append("")
    (out / "results.md").write_text("\n".join(lines))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("section", choices=["corpus", "scaling", "alpha", "quadriflow", "gallery", "targets", "cad",
                                            "pairs", "matched", "quadmesh", "all"])
    parser.add_argument("--meshes", default=str(SHARED))
    parser.add_argument("--only", default="")
    parser.add_argument("--time-limit", type=float, default=30)
    parser.add_argument("--model", default=None)
    parser.add_argument("--levels", type=int, default=4)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--cpu", type=int, default=1, help="core the targets section pins its runs to")
    parser.add_argument("--cli", default=None)
    parser.add_argument("--zip", default=None, help="add-on zip for the QuadriFlow comparison (default dist/)")
    parser.add_argument("--out", default=None)
    parser.add_argument("--angles", default="30,45", help="cad: the sharp angles, degrees")
    parser.add_argument("--run-timeout", type=float, default=60, help="cad: wall seconds per run")
    parser.add_argument("--jobs", type=int, default=2, help="cad, pairs: runs at a time")
    parser.add_argument("--radius", type=float, default=0.03, help="pairs: the --dipole-radius")
    parser.add_argument("--radii", default="0.02,0.03,0.04,0.05,0.06,0.08,0.1,0.12,0.14,0.16,0.2",
                        help="matched: the --dipole-radius values tried")
    parser.add_argument("--quad-size", type=float, default=1.0, help="quadmesh: the --quad-size")
    parser.add_argument("--alignments", default="0.02,0.03,0.05,0.08,0.12",
                        help="matched: the --curvature-alignment values tried")
    args = parser.parse_args()
    bench = Bench(args)
    only = [n for n in args.only.split(",") if n]
    if args.section in ("corpus", "all"):
        bench.corpus(only)
    if args.section in ("scaling", "all"):
        bench.scaling(args.model or "fertility_tri_10k.off", args.levels)
    if args.section in ("alpha", "all"):
        bench.alpha(args.model or "bunny.off")
    if args.section in ("quadriflow", "all"):
        bench.quadriflow(only)
    if args.section in ("gallery", "all"):
        bench.gallery()
    if args.section in ("targets", "all"):
        bench.targets(args.model or "fertility_14k.obj", args.repeat, args.cpu)
    if args.section in ("cad", "all"):
        bench.cad(only, [float(a) for a in args.angles.split(",") if a], args.run_timeout, args.jobs)
    if args.section in ("pairs", "all"):
        bench.pairs(only, args.radius, args.jobs)
    if args.section in ("quadmesh", "all"):
        bench.quadmesh(only, args.quad_size, args.jobs)
    if args.section in ("matched", "all"):
        bench.matched(only, [float(r) for r in args.radii.split(",") if r],
                      [float(c) for c in args.alignments.split(",") if c], args.jobs)


if __name__ == "__main__":
    main()
