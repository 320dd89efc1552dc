#!/usr/bin/env python3
"""robcal on a laser tracker's three-reflector pose data: held-out errors and identified frames.

Runs the protocol of docs/datasets.md on a checkout of a repository laid out as
LaserTrackerPoseData4KinIdent (N1N2N3Jval.csv, TransFlangtoNest0.csv, TransTractoWorld0.csv):

1. `robcal import three-reflectors` turns the poses into a measurement file (one row per pose).
2. Three parameter sets are identified: the registration (base B and tool T), joint offsets
   (B, T and the offsets of joints 2-5; joint 1's is B.Rz, joint 6's is T's) and the full model
   (every error parameter of the robot TOML).
3. Held out: k-fold over the poses, interleaved (pose i in fold i mod k) and contiguous (k
   blocks of consecutive poses). Each fold is identified on the other poses and evaluated
   (`robcal evaluate`, position of the measured point; `robcal predict`, orientation of frames).
4. Each set identified on every pose; its base B (tracker <- robot world) and tool T (faceplate
   <- tool) and the [controller_frame] `identify` registers are put beside the authors'
   transforms: the distance of their origins (mm) and the angle between their rotations (deg).

Only Python's standard library; robcal does the identification. Nothing here is specific to
the data but the file names and the parameter names of configs/robots/fanuc-r2000ic-165f.toml.
"""

import argparse
import csv
import hashlib
import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
POSES = "N1N2N3Jval.csv"
TOOL = "TransFlangtoNest0.csv"
BASE = "TransTractoWorld0.csv"
# The snapshot the figures of docs/datasets.md were measured on.
MEASURED_SHA256 = "7d3d2a860cc79ce31162e2756618f32182aad418ebd26d822c1cfac0bb36385e"

BASE_STEPS = ["B.Tx", "B.Ty", "B.Tz", "B.Rx", "B.Ry", "B.Rz"]
TOOL_POINT = ["T.Tx", "T.Ty", "T.Tz"]
TOOL_TURN = ["T.Rx", "T.Ry", "T.Rz"]
JOINT_OFFSETS = ["2.Rz", "3.Rz", "4.Rz", "5.Rz"]


def fail(message):
    print(f"error: {message}", file=sys.stderr)
    sys.exit(1)


# --- rotations (3x3 as lists of rows) -------------------------------------------------------


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def axis_rotation(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "x":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def intrinsic_xyz(rx, ry, rz):
    """A frame link's steps Rx·Ry·Rz (deg)."""
    return matmul(matmul(axis_rotation("x", rx), axis_rotation("y", ry)), axis_rotation("z", rz))


def fixed_xyz(rx, ry, rz):
    """The files' fixed-axis XYZ angles: R = Rz·Ry·Rx (deg)."""
    return matmul(matmul(axis_rotation("z", rz), axis_rotation("y", ry)), axis_rotation("x", rx))


def angle_between(a, b):
    """The angle of the rotation taking a to b (deg)."""
    r = matmul(transpose(a), b)
    c = max(-1.0, min(1.0, (r[0][0] + r[1][1] + r[2][2] - 1.0) / 2.0))
    return math.degrees(math.acos(c))


# --- files ----------------------------------------------------------------------------------


def read_transform(path):
    """A 3 x 4 matrix [R | t] of whitespace-separated numbers (mm)."""
    rows = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        fields = line.split()
        if len(fields) != 4:
            fail(f"{path}:{number}: {len(fields)} fields, expected 4 (a row of R, then t in mm)")
        try:
            rows.append([float(v) for v in fields])
        except ValueError:
            fail(f"{path}:{number}: expected four numbers, found `{line.strip()}`")
    if len(rows) != 3:
        fail(f"{path}: {len(rows)} rows, expected 3 (a 3 x 4 transform [R | t])")
    rotation = [r[:3] for r in rows]
    off = max(
        abs(sum(rotation[k][i] * rotation[k][j] for k in range(3)) - (i == j))
        for i in range(3)
        for j in range(3)
    )
    if off > 1e-6:
        fail(f"{path}: its 3 x 3 part is not a rotation (RᵀR differs from I by {off:.2e})")
    return rotation, [r[3] for r in rows]


def frame_link(model, name):
    """Rotation and translation (mm) of the frame link `name` of a robot TOML."""
    for link in model["links"]:
        if link["name"] == name:
            value = lambda k: float(link.get(k, 0.0))
            return (
                intrinsic_xyz(value("Rx"), value("Ry"), value("Rz")),
                [value("Tx"), value("Ty"), value("Tz")],
            )
    fail(f"the robot model has no link `{name}`")


def sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --- robcal ---------------------------------------------------------------------------------


class Robcal:
    def __init__(self, binary, log):
        self.binary = binary
        self.log = log

    def __call__(self, *args, check=True):
        command = [str(self.binary), *map(str, args)]
        with open(self.log, "a") as log:
            log.write("$ " + " ".join(command) + "\n")
            done = subprocess.run(command, capture_output=True, text=True)
            log.write(done.stdout + done.stderr + f"(exit {done.returncode})\n")
        if check and done.returncode != 0:
            fail(f"{' '.join(command)} exited {done.returncode}:\n{done.stderr}")
        return done


def write_rows(path, header, rows):
    path.write_text("\n".join([header, *rows]) + "\n")


def folds(count, k, kind):
    if kind == "interleaved":
        return [[i for i in range(count) if i % k == f] for f in range(k)]
    edges = [round(f * count / k) for f in range(k + 1)]
    return [list(range(edges[f], edges[f + 1])) for f in range(k)]


def orientation_errors(robcal, model, test, work):
    """Per row of `test` with rx, ry, rz: the angle (deg) from the predicted orientation."""
    with open(test) as f:
        rows = list(csv.DictReader(f))
    if not rows or "rx" not in rows[0]:
        return []
    predicted = work / "predicted.csv"
    robcal("predict", "--robot", model, "--joints", test, "--output", predicted)
    with open(predicted) as f:
        prediction = list(csv.DictReader(f))
    angle = lambda r: fixed_xyz(float(r["rx"]), float(r["ry"]), float(r["rz"]))
    return [angle_between(angle(p), angle(m)) for p, m in zip(prediction, rows)]


def statistics(errors):
    if not errors:
        return None
    n = len(errors)
    mean = sum(errors) / n
    return {
        "n": n,
        "mean": mean,
        "std_dev": math.sqrt(sum((e - mean) ** 2 for e in errors) / n),
        "rms": math.sqrt(sum(e * e for e in errors) / n),
        "max": max(errors),
    }


def identify(robcal, robot, data, output, parameters, extra):
    args = ["identify", "--robot", robot, "--data", data, "--output", output, *extra]
    if parameters is not None:
        args += ["--refit", ",".join(parameters)]
    return robcal(*args, check=False)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "checkout", type=Path, help="folder holding N1N2N3Jval.csv and the transforms"
    )
    parser.add_argument("--robcal", type=Path, default=ROOT / "target/release/robcal")
    parser.add_argument(
        "--robot", type=Path, default=ROOT / "configs/robots/fanuc-r2000ic-165f.toml"
    )
    parser.add_argument("--work", type=Path, default=Path("out/tracker-pose-dataset"))
    parser.add_argument("--folds", type=int, default=6)
    parser.add_argument("--row", default="frame", choices=["frame", "n1", "n2", "n3"])
    parser.add_argument("--sigma", help="the tracker's σ per coordinate (mm), for import")
    parser.epilog = "Arguments after `--` go to every robcal identify (e.g. -- --loss squared)."
    argv = sys.argv[1:]
    extra = argv[argv.index("--") + 1 :] if "--" in argv else []
    args = parser.parse_args(argv[: argv.index("--")] if "--" in argv else argv)
    args.identify_args = extra

    if not args.robcal.is_file():
        fail(f"{args.robcal} is missing: build it (cargo build --release) or give --robcal")
    if args.folds < 2:
        fail(f"--folds is {args.folds}, expected at least 2")
    files = {name: args.checkout / name for name in (POSES, TOOL, BASE)}
    for name, path in files.items():
        if not path.is_file():
            fail(f"{path} is missing: expected a checkout holding {', '.join(files)}")
    args.work.mkdir(parents=True, exist_ok=True)
    log = args.work / "robcal.log"
    log.write_text("")
    robcal = Robcal(args.robcal, log)

    digest = sha256(files[POSES])
    print(f"{files[POSES]}: SHA-256 {digest}")
    if digest != MEASURED_SHA256:
        print("  (not the snapshot docs/datasets.md was measured on: its figures do not apply)")

    data = args.work / "poses.csv"
    convert = ["import", "three-reflectors", files[POSES], "--row", args.row, "--output", data]
    if args.sigma:
        convert += ["--sigma", args.sigma]
    print(robcal(*convert).stderr, end="")
    lines = data.read_text().splitlines()
    header, rows = lines[0], lines[1:]
    frames = args.row == "frame"
    tool = TOOL_POINT + (TOOL_TURN if frames else [])
    sets = {
        "registration": BASE_STEPS + tool,
        "joint offsets": BASE_STEPS + tool + JOINT_OFFSETS,
        "full": None,
    }

    summary = {
        "data": str(files[POSES]),
        "sha256": digest,
        "poses": len(rows),
        "held_out": {},
        "frames": {},
    }
    print(
        f"\nheld out: {args.folds}-fold over {len(rows)} poses; position of the measured point (mm)"
        + (", orientation of the frame (deg)" if frames else "")
    )
    print(
        f"{'folds':<12} {'parameters':<14} {'n':>3} {'mean':>8} {'rms':>8} {'max':>8}"
        + (f" {'deg mean':>9} {'deg max':>8}" if frames else "")
        + "  failed folds"
    )
    for kind in ("interleaved", "contiguous"):
        for name, parameters in sets.items():
            errors, turns, failed, per_fold = [], [], [], []
            for f, test in enumerate(folds(len(rows), args.folds, kind)):
                fold = args.work / kind / name.replace(" ", "-") / f"fold-{f + 1}"
                fold.mkdir(parents=True, exist_ok=True)
                held = set(test)
                write_rows(
                    fold / "train.csv", header, [r for i, r in enumerate(rows) if i not in held]
                )
                write_rows(fold / "test.csv", header, [rows[i] for i in test])
                model = fold / "calibrated.toml"
                done = identify(
                    robcal, args.robot, fold / "train.csv", model, parameters, args.identify_args
                )
                if done.returncode != 0:
                    failed.append((f + 1, done.stderr.strip().splitlines()[-1:]))
                    continue
                report = json.loads(
                    robcal(
                        "evaluate", "--robot", model, "--data", fold / "test.csv", "--json"
                    ).stdout
                )
                errors += [p["as_given_mm"] for p in report[0]["points"]]
                per_fold.append((f + 1, report[0]["as_given"]["mean"]))
                turns += orientation_errors(robcal, model, fold / "test.csv", fold)
            s, t = statistics(errors), statistics(turns)
            summary["held_out"].setdefault(kind, {})[name] = {
                "position_mm": s,
                "orientation_deg": t,
                "fold_means_mm": dict(per_fold),
                "failed": failed,
            }
            cells = (
                f"{s['n']:>3} {s['mean']:>8.4f} {s['rms']:>8.4f} {s['max']:>8.4f}"
                if s
                else f"{0:>3} {'-':>8} {'-':>8} {'-':>8}"
            )
            if frames:
                cells += f" {t['mean']:>9.4f} {t['max']:>8.4f}" if t else f" {'-':>9} {'-':>8}"
            print(f"{kind:<12} {name:<14} {cells}  {', '.join(str(n) for n, _ in failed) or '-'}")
            print(
                f"{'':<12} {'':<14} mean per fold: "
                + ", ".join(f"{n}: {m:.3f}" for n, m in per_fold)
            )
            for n, message in failed:
                print(f"  fold {n}: {' '.join(message)}")

    tool_rotation, tool_origin = read_transform(files[TOOL])
    base_rotation, base_origin = read_transform(files[BASE])
    print(
        f"\nidentified on all {len(rows)} poses, beside the authors' transforms:"
        " origin distance (mm) / rotation angle (deg)"
    )
    print(
        f"{'parameters':<14} {'fit mean':>9} {'base B':>16} {'controller frame':>18} {'tool T':>16}"
    )
    for name, parameters in sets.items():
        model_path = args.work / f"calibrated-{name.replace(' ', '-')}.toml"
        done = identify(robcal, args.robot, data, model_path, parameters, args.identify_args)
        if done.returncode != 0:
            print(f"{name:<14} failed: {done.stderr.strip()}")
            continue
        fit = next((l for l in done.stdout.splitlines() if " points: mean error " in l), "")
        after = fit.split(" mm after")[0].rsplit(" ", 1)[-1] if fit else "?"
        model = tomllib.loads(model_path.read_text())
        rb, tb = frame_link(model, "B")
        rt, tt = frame_link(model, "T")
        # The tool is the authors' nest frame only when the rows are that frame; N2 alone is
        # its origin without its orientation; N1 or N3 is neither.
        tool_compared = None
        if frames:
            tool_compared = (math.dist(tt, tool_origin), angle_between(rt, tool_rotation))
        elif args.row == "n2":
            tool_compared = (math.dist(tt, tool_origin), None)
        compared = {
            "base": (math.dist(tb, base_origin), angle_between(rb, base_rotation)),
            "tool": tool_compared,
            "controller_frame": None,
        }
        # `identify --refit` registers no frame: it writes the given model's (the identity).
        cf = model.get("controller_frame", {})
        tc, angles = cf.get("position", [0, 0, 0]), cf.get("angles", [0, 0, 0])
        if any(v != 0 for v in tc + angles):
            rc = fixed_xyz(*angles)
            compared["controller_frame"] = (
                math.dist(tc, base_origin),
                angle_between(rc, base_rotation),
            )
        summary["frames"][name] = {
            "fit_mean_mm": float(after),
            **{k: v and {"origin_mm": v[0], "rotation_deg": v[1]} for k, v in compared.items()},
        }

        def cell(k):
            if compared[k] is None:
                return "identity" if k == "controller_frame" else "-"
            d, a = compared[k]
            return f"{d:.3f} / " + ("-" if a is None else f"{a:.4f}")

        print(
            f"{name:<14} {after:>9} {cell('base'):>16} {cell('controller_frame'):>18}"
            f" {cell('tool'):>16}"
        )
    (args.work / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"\nevery robcal command and its output: {log}; figures: {args.work / 'summary.json'}")


if __name__ == "__main__":
    main()
