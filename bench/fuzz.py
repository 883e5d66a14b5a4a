#!/usr/bin/env python3
"""Mutation fuzz of the CLI (standard library only): broken copies of small meshes, laid out with
random options. Every run must end with exit 0 (a layout, valid or reported not valid), or 1 (no layout) or 2 (bad
input) with one `error: ...` line, within its time-out and without a signal; the others are printed as BAD and their
mesh is kept in OUTDIR.

    python3 bench/fuzz.py OUTDIR [--runs 200] [--seed 1] [--cli build/bin/quadmatch] [--run-timeout 300]

The meshes: the CLI's analytic shapes, and some small shared meshes when ../shared/meshes is there.
The options: some at the edges of their ranges, and random sharp-edge and field files.
"""

import argparse
import json
import math
import random
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run import ROOT, read_off_or_obj  # noqa: E402

SHARED = ["bunny.off", "elk.off", "fandisk.off", "kitten.off", "bumpy_sphere.off", "spot.obj", "cup.off"]


def size_of(v):
    return max(max(x[i] for x in v) - min(x[i] for x in v) for i in range(3))


def merge_into_quads(rng, f):
    """Half of the triangle pairs that share an edge become quads (a mixed mesh)."""
    first_face = {}
    for i, t in enumerate(f):
        for a in range(3):
            first_face.setdefault((t[a], t[(a + 1) % 3]), i)
    used, quads = set(), []
    for i, t in enumerate(f):
        if i in used or len(t) != 3 or rng.random() < 0.5:
            continue
        for a in range(3):
            j = first_face.get((t[(a + 1) % 3], t[a]))
            if j is None or j in used or j == i or len(f[j]) != 3:
                continue
            far = [x for x in f[j] if x not in (t[a], t[(a + 1) % 3])]
            if len(far) == 1:
                used.update((i, j))
                quads.append([t[a], far[0], t[(a + 1) % 3], t[(a + 2) % 3]])
                break
    return [t for i, t in enumerate(f) if i not in used] + quads


def mutate(rng, v, f, kind):
    nv, d = len(v), size_of(v)
    if kind == "delete" and len(f) > 4:
        for _ in range(rng.randint(1, max(1, len(f) // 20))):
            f.pop(rng.randrange(len(f)))
    elif kind == "flip":
        for _ in range(rng.randint(1, 5)):
            f[rng.randrange(len(f))].reverse()
    elif kind == "duplicate_face":
        f.append(list(f[rng.randrange(len(f))]))
    elif kind == "weld":
        a, b = rng.randrange(nv), rng.randrange(nv)
        f[:] = [[a if i == b else i for i in t] for t in f]
    elif kind == "coincide":
        v[rng.randrange(nv)] = list(v[rng.randrange(nv)])
    elif kind == "noise":
        s = rng.choice([1e-6, 1e-3, 0.05, 0.5]) * d
        for x in v:
            for i in range(3):
                x[i] += rng.gauss(0, s)
    elif kind == "collapse_region":
        c, r = v[rng.randrange(nv)], rng.uniform(0.05, 0.3) * d
        for x in v:
            if math.dist(x, c) < r:
                x[:] = [c[i] + (x[i] - c[i]) * 1e-9 for i in range(3)]
    elif kind == "not_finite":
        v[rng.randrange(nv)][rng.randrange(3)] = rng.choice([float("nan"), float("inf"), 1e300])
    elif kind == "isolated_vertex":
        v.append([rng.random(), rng.random(), rng.random()])
    elif kind == "tiny_part":  # a triangle or a tetrahedron beside the mesh
        c, s, base = v[rng.randrange(nv)], rng.choice([1e-9, 1e-3, 1.0]), len(v)
        v.extend([[c[0], c[1], c[2] + 2], [c[0] + s, c[1], c[2] + 2], [c[0], c[1] + s, c[2] + 2],
                  [c[0], c[1], c[2] + 2 + s]])
        if rng.random() < 0.5:
            f.append([base, base + 1, base + 2])
        else:
            f.extend([[base, base + 2, base + 1], [base, base + 1, base + 3], [base + 1, base + 2, base + 3],
                      [base, base + 3, base + 2]])
    elif kind == "t_junction":
        t = f.pop(rng.randrange(len(f)))
        v.append([(v[t[0]][i] + v[t[1]][i]) / 2 for i in range(3)])
        f.extend([[t[0], len(v) - 1, t[2]], [len(v) - 1, t[1], t[2]]])
    elif kind == "degenerate_face":
        t = f[rng.randrange(len(f))]
        f.append([t[0], t[0], t[1]])
    elif kind == "fan_split":
        t = f.pop(rng.randrange(len(f)))
        v.append([sum(v[k][i] for k in t) / len(t) for i in range(3)])
        f.extend([[t[k], t[(k + 1) % len(t)], len(v) - 1] for k in range(len(t))])
    elif kind == "flatten":  # scaled to nearly 0 along one axis
        axis = rng.randrange(3)
        for x in v:
            x[axis] *= 1e-12
    elif kind == "thin":
        axis, s = rng.randrange(3), rng.choice([1e-2, 1e-4])
        for x in v:
            x[axis] *= s
    elif kind == "quads":
        f[:] = merge_into_quads(rng, f)
    elif kind == "copy":  # a second copy beside it, as large or smaller
        s, base = rng.choice([1.0, 0.05, 1e-3]), len(v)
        v.extend([[x[0] * s + 2 * d, x[1] * s, x[2] * s] for x in list(v)])
        f.extend([[i + base for i in t] for t in list(f)])
    elif kind == "needle":
        a = rng.randrange(nv)
        v[a] = [v[a][0] + rng.choice([1, 10, 100]) * d, v[a][1], v[a][2]]
    elif kind == "hole":
        c, r = v[rng.randrange(nv)], rng.uniform(0.1, 0.5) * d
        f[:] = [t for t in f if math.dist(v[t[0]], c) > r] or f[:1]


KINDS = ["delete", "flip", "duplicate_face", "weld", "coincide", "noise", "collapse_region", "not_finite",
         "isolated_vertex", "tiny_part", "t_junction", "degenerate_face", "fan_split", "flatten", "thin", "quads",
         "copy", "needle", "hole"]


# Edge values of the options (every one in range: a run must still end in a layout or one error line).
OPTION_VALUES = {
    "--alpha": ["0", "1e-9", "1e6"], "--rho": ["1.0001", "1e6"], "--sizing": ["1e-6", "0.5", "1"],
    "--lmax-factor": ["1e-3", "1e6"], "--mip-gap": ["0", "0.99"],
    "--field-smoothing": ["0", "0.2", "1"], "--curvature-alignment": ["0", "1e6"],
    "--smoothed-alignment": ["0", "1e6"], "--spike-defect": ["0.01", "179.9"], "--max-irregular": ["0", "1"],
    "--field-guidance": ["surface", "smoothed"],
}
FLAGS = ["--no-feature-split", "--keep-spiral-stop", "--no-quad-structure"]


def side_files(rng, v, f, out, n):
    """Random sharp-edge and field files for the mesh (some of their lines broken)."""
    options = []
    if rng.random() < 0.15:
        edges = sorted({tuple(sorted((t[k], t[(k + 1) % len(t)]))) for t in f for k in range(len(t))})
        lines = [f"{a} {b}" for a, b in rng.sample(edges, min(len(edges), rng.randint(1, 60)))]
        if rng.random() < 0.3:
            lines.append(rng.choice([f"{len(v) + 5} 0", "0 0", "-1 2", "1", "x y", f"{lines[0] if lines else '0 1'}"]))
        path = out / f"case{n}.sharp"
        path.write_text("\n".join(lines) + "\n")
        options += ["--sharp-edges", str(path)]
    if rng.random() < 0.1:
        lines = [" ".join(repr(rng.gauss(0, 1) * rng.choice([1, 1e-150, 1e150])) for _ in range(3)) for _ in f]
        if rng.random() < 0.3 and lines:
            lines[rng.randrange(len(lines))] = rng.choice(["0 0 0", "nan 1 0", "1 0", "1 0 0 0"])
        path = out / f"case{n}.field"
        path.write_text("\n".join(lines) + "\n")
        options += ["--field-in", str(path)]
    return options


def write_obj(path, v, f):
    with open(path, "w") as out:
        out.writelines("v %r %r %r\n" % tuple(x) for x in v)
        out.writelines("f " + " ".join(str(i + 1) for i in t) + "\n" for t in f)


def fuzz_arguments(doc, runs, run_timeout):
    """The fuzzers' command line (this one's and bytefuzz.py's), parsed; OUTDIR made."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--runs", type=int, default=runs)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--cli", type=Path, default=ROOT / "build" / "bin" / "quadmatch")
    parser.add_argument("--run-timeout", type=float, default=run_timeout)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    return args


def main():
    args = fuzz_arguments(__doc__, 200, 300)
    rng = random.Random(args.seed)
    bases = []
    for shape, resolution in [("sphere", 6), ("torus", 6), ("cube", 4), ("lshape", 4), ("frame", 4), ("square", 4),
                              ("cube", 2)]:
        path = args.out / f"base_{shape}_{resolution}.obj"
        subprocess.run([str(args.cli), "generate", shape, "-o", str(path), "--resolution", str(resolution)],
                       check=True, capture_output=True)
        bases.append(path)
    bases += [p for p in (ROOT.parent / "shared" / "meshes" / n for n in SHARED) if p.exists()]
    bad = 0
    for n in range(args.runs):
        base = rng.choice(bases)
        vertices, faces = read_off_or_obj(base)
        v, f = [list(x) for x in vertices], [list(t) for t in faces]
        kinds = rng.sample(KINDS, rng.choice([1, 1, 1, 2, 3]))
        for kind in kinds:
            mutate(rng, v, f, kind)
        mesh, stats = args.out / f"case{n}.obj", args.out / f"case{n}.json"
        write_obj(mesh, v, f)
        options = []
        if rng.random() < 0.4:
            options += ["--sharp-angle", str(rng.choice([20, 30, 45, 60, 89]))]
        if rng.random() < 0.2:
            options += ["--dipole-radius", str(rng.choice([0.03, 0.1]))]
        if rng.random() < 0.2:
            options += ["--alpha", str(rng.choice([0, 1, 20]))]
        for name in rng.sample(sorted(OPTION_VALUES), rng.choice([0, 0, 1, 2])):
            options += [name, rng.choice(OPTION_VALUES[name])]
        options += [flag for flag in FLAGS if rng.random() < 0.07]
        options += side_files(rng, v, f, args.out, n)
        limit = rng.choice(["10", "10", "10", "1", "0.01"])
        command = [str(args.cli), "layout", str(mesh), "--time-limit", limit, "-o", str(args.out / f"case{n}_out.obj"),
                   "--stats", str(stats)] + options
        try:
            run = subprocess.run(command, capture_output=True, text=True, timeout=args.run_timeout)
            code, errors = run.returncode, run.stderr.strip().splitlines()
        except subprocess.TimeoutExpired:
            code, errors = "timeout", []
        # (Exit 1, no layout found, is an answer too, with its reason on one line.)
        wrong = code not in (0, 1, 2) or (code in (1, 2) and (len(errors) != 1 or not errors[0].startswith("error: ")))
        summary = ""
        if code == 0 and stats.exists():
            layout = json.loads(stats.read_text()).get("layout") or {}
            summary = f"{layout.get('patches')} patches, valid {layout.get('valid')}"
        print(f"{'BAD ' if wrong else ''}case{n} {base.name} {kinds} {options} exit {code} {summary} "
              f"{errors[-1][:160] if errors else ''}", flush=True)
        bad += wrong
        if not wrong:
            for path in (mesh, stats, args.out / f"case{n}_out.obj", args.out / f"case{n}.sharp",
                         args.out / f"case{n}.field"):
                path.unlink(missing_ok=True)
    print(f"{bad} of {args.runs} runs BAD")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
