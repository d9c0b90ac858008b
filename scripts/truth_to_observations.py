#!/usr/bin/env python3
"""Makes a `ttvision predict` observation CSV (header t,x,y,z) from a dataset's truth.jsonl:
the truth ball centre at each frame's timestamp where at least --min-cameras cameras see it,
plus Gaussian noise of --sigma metres per axis (seeded, so reproducible).

    scripts/truth_to_observations.py DATASET --out obs.csv [--sigma 0.0015] [--seed 1]
"""
import argparse
import json
import os
import random
import sys


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("--out", required=True)
    parser.add_argument("--sigma", type=float, default=0.0015)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--min-cameras", type=int, default=2)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    rows = 0
    tmp = args.out + ".tmp"
    with open(os.path.join(args.dataset, "truth.jsonl")) as truth, open(tmp, "w") as out:
        out.write("t,x,y,z\n")
        for line in truth:
            if not line.strip():
                continue
            frame = json.loads(line)
            ball = frame.get("ball")
            if not ball or len(ball.get("visible_in", [])) < args.min_cameras:
                continue
            t_ns = int(frame["timestamp_ns"])
            p = [c + rng.gauss(0.0, args.sigma) for c in ball["position"]]
            out.write("%d.%09d,%.6f,%.6f,%.6f\n" % (t_ns // 10**9, t_ns % 10**9, *p))
            rows += 1
    os.replace(tmp, args.out)
    print("wrote %s: %d observations" % (args.out, rows), file=sys.stderr)


if __name__ == "__main__":
    main()
