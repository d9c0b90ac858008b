"""End-to-end: `ttvision calibrate` against OpenCV's own stereo_calib sample
(samples/cpp/stereo_calib.cpp, built unmodified) on the sample's image pairs (Debian's
opencv-doc: examples/data/left01.jpg ... right14.jpg, 13 pairs, a 9x6 inner-corner board).
Both figures are printed side by side; ours must be no worse than the sample's:

- stereo RMS: the sample's "done with RMS error=" (cv::stereoCalibrate's RMS, sqrt of the sum of
  squared 2D reprojection errors over both cameras / all points) against the report's
  bundle.pairs[0].stereo_rms_px (the same over both cameras and the poses both saw);
- epipolar error: the sample's "average epipolar err =" (per corner pair, both corners
  undistorted, the sum of the two point-to-epipolar-line distances, averaged over corner pairs)
  against bundle.pairs[0].epipolar_px (the same definition).

Exits 77 (ctest's SKIP_RETURN_CODE) when the sample or its images are not installed.

    python3 tests/calib/stereo_sample_test.py --binary build/bin/ttvision \
        --sample build/tests/opencv_stereo_calib --data /usr/share/doc/opencv-doc/examples/data
"""

import argparse
import glob
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

SKIP = 77
IMAGE_LIST = "stereo_calib.xml"


def skip(reason):
    print(f"SKIP: {reason}")
    sys.exit(SKIP)


def read_image_list(path):
    """The file names of the sample's image list (an OpenCV FileStorage string sequence)."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    body = re.search(r"<imagelist>(.*)</imagelist>", text, re.S)
    if body is None:
        raise SystemExit(f"{path}: no <imagelist>")
    return re.findall(r'"([^"]+)"', body.group(1))


def read_camera_matrix(text, name):
    """fx, fy, cx, cy of matrix `name` in an OpenCV YAML file (intrinsics.yml)."""
    m = re.search(name + r":\s*!!opencv-matrix.*?data:\s*\[([^\]]*)\]", text, re.S)
    if m is None:
        return None
    v = [float(x) for x in m.group(1).replace("\n", " ").split(",")]
    return {"fx": v[0], "fy": v[4], "cx": v[2], "cy": v[5]}


def run_sample(sample, data, pairs, work):
    """Runs the sample with -nr in `work`, a copy of its images and list: its image list holds
    bare file names (read relative to the working folder) and it writes intrinsics.yml and
    extrinsics.yml there."""
    os.makedirs(work)
    for left, right in pairs:
        shutil.copy(os.path.join(data, left), work)
        shutil.copy(os.path.join(data, right), work)
    shutil.copy(os.path.join(data, IMAGE_LIST), work)
    p = subprocess.run([sample, "-nr", IMAGE_LIST], cwd=work, capture_output=True, text=True,
                       timeout=240)
    out = p.stdout + p.stderr
    if p.returncode != 0:
        raise SystemExit(f"stereo_calib exited with {p.returncode}:\n{out}")
    rms = re.search(r"done with RMS error=\s*([0-9.eE+-]+)", out)
    epi = re.search(r"average epipolar err =\s*([0-9.eE+-]+)", out)
    detected = re.search(r"(\d+) pairs have been successfully detected", out)
    if rms is None or epi is None or detected is None:
        raise SystemExit(f"stereo_calib printed no RMS or epipolar error:\n{out}")
    result = {"rms": float(rms.group(1)), "epipolar": float(epi.group(1)),
              "pairs": int(detected.group(1)), "cameras": [None, None]}
    intrinsics = os.path.join(work, "intrinsics.yml")
    if os.path.exists(intrinsics):
        with open(intrinsics, encoding="utf-8") as f:
            text = f.read()
        result["cameras"] = [read_camera_matrix(text, "M1"), read_camera_matrix(text, "M2")]
    return result


def run_ours(binary, data, work):
    os.makedirs(work)
    report = os.path.join(work, "report.json")
    cameras = (f"left={os.path.join(data, 'left[0-9]*.jpg')};"
               f"right={os.path.join(data, 'right[0-9]*.jpg')}")
    cmd = [binary, "calibrate", "--camera", cameras, "--columns", "10", "--rows", "7",
           "--square-m", "0.025", "--mode", "full", "--out", os.path.join(work, "rig.yaml"),
           "--report", report]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    if p.returncode != 0:
        raise SystemExit(f"ttvision calibrate exited with {p.returncode}:\n{p.stdout}{p.stderr}")
    print(p.stdout, end="")
    with open(report, encoding="utf-8") as f:
        r = json.load(f)
    pairs = r["bundle"]["pairs"]
    if len(pairs) != 1 or pairs[0]["cameras"] != ["left", "right"]:
        raise SystemExit(f"expected one pair left-right in the report, got {pairs}")
    by_name = {c["camera"]: c for c in r["bundle"]["cameras"]}
    return {"rms": pairs[0]["stereo_rms_px"], "epipolar": pairs[0]["epipolar_px"],
            "pairs": pairs[0]["views"],
            "cameras": [{k: by_name[n][k] for k in ("fx", "fy", "cx", "cy")}
                        for n in ("left", "right")]}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", required=True, help="the ttvision binary")
    parser.add_argument("--sample", default="", help="OpenCV's stereo_calib sample, built")
    parser.add_argument("--data", required=True, help="opencv-doc's examples/data folder")
    parser.add_argument("--keep", help="work in this folder and keep it (default: a temporary one)")
    args = parser.parse_args()

    if not args.sample or not os.path.exists(args.sample):
        skip("OpenCV's stereo_calib sample was not built (opencv-doc or highgui missing)")
    image_list = os.path.join(args.data, IMAGE_LIST)
    if not os.path.exists(image_list):
        skip(f"{image_list} is missing (install opencv-doc)")
    names = read_image_list(image_list)
    pairs = list(zip(names[0::2], names[1::2]))
    missing = [n for n in names if not os.path.exists(os.path.join(args.data, n))]
    if missing:
        skip(f"opencv-doc's images are missing: {', '.join(missing)}")

    # The i-th files of each camera's glob (sorted) form a frame set: the same pairs, in the
    # same order, as the sample's list.
    lefts = sorted(os.path.basename(p) for p in glob.glob(os.path.join(args.data, "left[0-9]*.jpg")))
    rights = sorted(os.path.basename(p) for p in glob.glob(os.path.join(args.data, "right[0-9]*.jpg")))
    if list(zip(lefts, rights)) != pairs:
        raise SystemExit(f"the globs pair {list(zip(lefts, rights))}, the sample {pairs}")

    work = args.keep or tempfile.mkdtemp(prefix="ttv_stereo_sample_")
    try:
        theirs = run_sample(args.sample, args.data, pairs, os.path.join(work, "opencv"))
        ours = run_ours(args.binary, args.data, os.path.join(work, "ttvision"))
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)

    print(f"\n{len(pairs)} image pairs of {args.data}")
    print(f"{'':24}{'ttvision':>12}{'stereo_calib':>14}")
    print(f"{'pairs used':24}{ours['pairs']:>12d}{theirs['pairs']:>14d}")
    print(f"{'stereo RMS (px)':24}{ours['rms']:>12.4f}{theirs['rms']:>14.4f}")
    print(f"{'epipolar error (px)':24}{ours['epipolar']:>12.4f}{theirs['epipolar']:>14.4f}")
    for i, name in enumerate(("left", "right")):
        if theirs["cameras"][i] is None:
            continue
        for k in ("fx", "fy", "cx", "cy"):
            label = f"{name} {k} (px)"
            print(f"{label:24}{ours['cameras'][i][k]:>12.2f}{theirs['cameras'][i][k]:>14.2f}")

    failures = []
    if ours["pairs"] < theirs["pairs"]:
        failures.append(f"ttvision used {ours['pairs']} pairs, the sample {theirs['pairs']}")
    if ours["rms"] > theirs["rms"]:
        failures.append(f"stereo RMS {ours['rms']:.4f} px > the sample's {theirs['rms']:.4f} px")
    if ours["epipolar"] > theirs["epipolar"]:
        failures.append(f"epipolar error {ours['epipolar']:.4f} px > the sample's "
                        f"{theirs['epipolar']:.4f} px")
    if failures:
        print("FAIL: " + "; ".join(failures))
        return 1
    print("OK: no worse than OpenCV's stereo_calib sample")
    return 0


if __name__ == "__main__":
    sys.exit(main())
