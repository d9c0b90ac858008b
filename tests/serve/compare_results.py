"""Compares the ball and racket messages of two Envelope JSONL files (a recording's export and
its replay through `ttvision process`) frame by frame. Prints a JSON report; exit 1 if they
differ beyond `--tolerance` metres (or unit-normal components)."""

import argparse
import json
import sys


def load(path, kinds):
    out = {}
    with open(path) as f:
        for line in f:
            e = json.loads(line)
            for kind in kinds:
                if kind in e:
                    out[(kind, int(e[kind]["frame"]))] = e[kind]
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("recorded")
    parser.add_argument("replayed")
    parser.add_argument("--tolerance", type=float, default=1e-9)
    args = parser.parse_args()
    kinds = ("ball", "racket", "stroke")
    a, b = load(args.recorded, kinds), load(args.replayed, kinds)
    report = {"recorded": {k: sum(1 for key in a if key[0] == k) for k in kinds},
              "replayed": {k: sum(1 for key in b if key[0] == k) for k in kinds}}
    worst, differing, missing = 0.0, [], []
    for key, m in a.items():
        if key not in b:
            missing.append(key)
            continue
        r = b[key]
        fields = ("position", "velocity") if key[0] == "ball" else ("position", "normal") if key[0] == "racket" else ()
        for field in fields:
            for axis in "xyz":
                d = abs(m[field][axis] - r[field][axis])
                worst = max(worst, d)
                if d > args.tolerance:
                    differing.append((key, field, axis, d))
        if key[0] == "stroke" and m["type"] != r["type"]:
            differing.append((key, "type"))
        if m.get("measured") != r.get("measured"):
            differing.append((key, "measured"))
    extra = [key for key in b if key not in a and key[1] <= max(k[1] for k in a)] if a else []
    report.update({"max_difference": worst, "differing": len(differing), "missing_in_replay": len(missing),
                   "extra_in_replay": len(extra), "examples": [str(x) for x in (differing + missing + extra)[:5]]})
    print(json.dumps(report))
    sys.exit(0 if not differing and not missing and not extra and a else 1)


if __name__ == "__main__":
    main()
