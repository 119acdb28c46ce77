#!/usr/bin/env python3
"""Write tests/data/nbrdf_best_known.csv from `facetfit bench` runs.

Usage: best_known.py THOROUGH_DIR POP200_SEED1_DIR POP200_SEED2_DIR POP200_SEED3_DIR > CSV

Each DIR is the --out folder of one run:
  facetfit bench --presets thorough --no-analytic --out THOROUGH_DIR
  facetfit bench --presets fast --population 200 --seed S --no-analytic --out POP200_SEEDS_DIR
The CSV holds, per NBRDF material and model, each run's eps and their least, the "best known"
that tests/fit_nbrdf.rs holds the default fast fit to (within 1 %).
"""
import csv
import sys


def eps_of(folder):
    out = {}
    with open(f"{folder}/bench.csv", newline="") as f:
        for row in csv.DictReader(f):
            if row["model"] != "all":
                out[(row["material"], row["model"])] = float(row["eps"])
    return out


def main(argv):
    if len(argv) != 5:
        sys.exit(__doc__)
    runs = [eps_of(d) for d in argv[1:]]
    keys = sorted(runs[0])
    for r in runs[1:]:
        if sorted(r) != keys:
            sys.exit("the runs do not cover the same materials and models")
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(["material", "model", "thorough", "pop200_seed1", "pop200_seed2",
                "pop200_seed3", "best_known"])
    for k in keys:
        vals = [r[k] for r in runs]
        w.writerow([k[0], k[1], *(repr(v) for v in vals), repr(min(vals))])


if __name__ == "__main__":
    main(sys.argv)
