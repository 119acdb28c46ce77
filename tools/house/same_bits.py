#!/usr/bin/env python3
"""Compare the fits of two facetfit binaries bit for bit.

    tools/house/same_bits.py BEFORE AFTER [--work DIR]

Writes a MERL file for each of the 20 NBRDF networks of data/nbrdf/ (with BEFORE's `synth`),
fits all four models with the `fast` preset and, on three of them, with a reduced `paper`
preset (population 300, 8 generations), with both binaries, and compares every field of
`fit --json` except the wall time: ε, RMSE, N, evaluations, warnings, options and every
parameter must be equal as JSON text (serde prints the shortest representation that
round-trips, so equal text is equal bits). With --ignore FIELD (repeatable) those fields are
left out too, e.g. --ignore warnings across a change that adds warnings. Prints one line per
material and preset, then 'N passed, N failed'; exits 1 on any difference.
"""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ["chrome", "blue-acrylic", "pvc"]


def fits(binary, merl, extra, ignore):
    out = subprocess.run([binary, "fit", str(merl), "--json", *extra],
                         check=True, capture_output=True, text=True).stdout
    rows = json.loads(out)
    for r in rows:
        for field in ["wall_s", *ignore]:
            r.pop(field, None)
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--work", default=None)
    ap.add_argument("--ignore", action="append", default=[])
    a = ap.parse_args()
    work = pathlib.Path(a.work or tempfile.mkdtemp(prefix="same-bits-"))
    work.mkdir(parents=True, exist_ok=True)
    passed = failed = 0
    for net in sorted((ROOT / "data" / "nbrdf").glob("*.json")):
        merl = work / (net.stem + ".binary")
        if not merl.exists():
            subprocess.run([a.before, "synth", "-o", str(merl), "--nbrdf", str(net)],
                           check=True, capture_output=True)
        runs = [("fast", [])]
        if net.stem in PAPER:
            runs.append(("paper", ["--preset", "paper", "--population", "300",
                                   "--generations", "8"]))
        for name, extra in runs:
            b, c = fits(a.before, merl, extra, a.ignore), fits(a.after, merl, extra, a.ignore)
            same = json.dumps(b, sort_keys=True) == json.dumps(c, sort_keys=True)
            eps = " ".join(f"{r['params']['model'] if 'params' in r else r.get('model')}={r['eps']:.6e}"
                           for r in c)
            print(f"{'same' if same else 'DIFFERENT':9} {net.stem:22} {name:5} {eps}")
            if same:
                passed += 1
            else:
                failed += 1
                for x, y in zip(b, c):
                    if x != y:
                        print("   before:", json.dumps(x, sort_keys=True))
                        print("   after: ", json.dumps(y, sort_keys=True))
    print(f"{passed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
