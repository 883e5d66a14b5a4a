#!/usr/bin/env python3
"""Byte-level fuzz of the mesh readers (standard library only): the small files of tests/data with
bytes changed, deleted, inserted (numbers, NaN, separators), copied from elsewhere in the file, or
cut off, given to `info` and `layout`. Every run must end with exit 0, or 1 or 2 with one
`error: ...` line, within its time-out and without a signal; the others are printed as BAD and their
file is kept in OUTDIR.

    python3 bench/bytefuzz.py OUTDIR [--runs 500] [--seed 1] [--cli build/bin/quadmatch] [--run-timeout 60]
"""

import random
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fuzz import ROOT, fuzz_arguments  # noqa: E402
INSERTS = [b"-", b"9999999999", b"nan", b" ", b"\n", b"e308", b"0", b"1e-320", b"\x00", b"/", b"#"]


def mutated(rng, data):
    b = bytearray(data)
    for _ in range(rng.choice([1, 1, 2, 5, 20])):
        if not b:
            break
        i, k = rng.randrange(len(b)), rng.random()
        if k < 0.3:
            b[i] = rng.randrange(256)
        elif k < 0.5:
            del b[i:i + rng.randint(1, 50)]
        elif k < 0.7:
            b[i:i] = rng.choice(INSERTS)
        elif k < 0.85:
            j = rng.randrange(len(b))
            b[i:i] = b[j:j + rng.randint(1, 200)]
        else:
            del b[i:]
    return bytes(b)


def main():
    args = fuzz_arguments(__doc__, 500, 60)
    rng = random.Random(args.seed)
    files = sorted(p for p in (ROOT / "tests" / "data").iterdir()
                   if p.suffix in (".obj", ".off", ".ply", ".stl") and p.stat().st_size < 200_000)
    bad = 0
    for n in range(args.runs):
        source = rng.choice(files)
        path = args.out / f"case{n}{source.suffix}"
        path.write_bytes(mutated(rng, source.read_bytes()))
        wrong_here = False
        for command in (["info", str(path)],
                        ["layout", str(path), "--stop-after", rng.choice(["field", "layout"]), "--time-limit", "5"]):
            try:
                run = subprocess.run([str(args.cli)] + command, capture_output=True, text=True, errors="replace",
                                     timeout=args.run_timeout)
                code, errors = run.returncode, run.stderr.strip().splitlines()
            except subprocess.TimeoutExpired:
                code, errors = "timeout", []
            wrong = code not in (0, 1, 2) or (code in (1, 2) and (len(errors) != 1 or not errors[0].startswith("error: ")))
            if wrong:
                print(f"BAD {path.name} (from {source.name}) {command[0]} exit {code} {errors[-2:]}", flush=True)
            wrong_here |= wrong
        bad += wrong_here
        if not wrong_here:
            path.unlink()
    print(f"{bad} of {args.runs} files BAD")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
