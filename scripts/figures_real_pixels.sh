#!/usr/bin/env bash
# The simulator's hard cases for real pixels (issue 19), as in the README's figures: one
# broadcast-like camera (rig preset broadcast1, a white ball about 5 px across, white clothes)
# at 25-240 fps with H.264 or JPEG, colour or mono8, white or orange; 2D recall against
# labels_2d.csv and the monocular bounces against the truth. Prints one line per case.
#   scripts/figures_real_pixels.sh [BUILD_DIR] [WORK_DIR] [SECONDS]
set -euo pipefail
build=${1:-build}
work=${2:-$(mktemp -d)}
seconds=${3:-20}
ttv="$build/bin/ttvision"
base=config/scenarios/ball_broadcast.yaml
mkdir -p "$work"
case_file() {  # name, sed edits of the base scenario
  local name=$1; shift
  sed "$@" "$base" > "$work/$name.yaml"
}
case_file h264_25 -e 's/^seed: .*/seed: 19/'
case_file jpeg_mono_25 -e 's/^  compression: .*/  compression: jpeg/' -e 's/^  white_clothes: true.*/  white_clothes: true\n  mono: true/'
case_file h264_60 -e 's/^  frame_rate: .*/  frame_rate: 60/' -e 's/^  exposure_s: .*/  exposure_s: 0.008/'
case_file h264_120 -e 's/^  frame_rate: .*/  frame_rate: 120/' -e 's/^  exposure_s: .*/  exposure_s: 0.004/'
case_file h264_240 -e 's/^  frame_rate: .*/  frame_rate: 240/' -e 's/^  exposure_s: .*/  exposure_s: 0.002/'
case_file orange_h264_25 -e 's/^  ball_color: .*/  ball_color: orange/'
printf '%-16s %8s %8s %8s %8s %10s | %7s %7s %9s %9s %9s %6s\n' case frames rec3 rec6 med_px fp/frame \
  bounces recall pos_med_mm spd_in_err spd_out_err false
for name in h264_25 jpeg_mono_25 h264_60 h264_120 h264_240 orange_h264_25; do
  colour=white
  [[ $name == orange* ]] && colour=orange
  duration=$seconds
  [[ $name == h264_120 || $name == h264_240 ]] && duration=$(( seconds / 2 ))
  rm -rf "$work/$name"
  "$ttv" simulate --scenario "$work/$name.yaml" --duration "$duration" --out "$work/$name" > /dev/null
  "$ttv" process "$work/$name" --camera-only --colour $colour --no-shadow-correction --out "$work/$name.jsonl" > /dev/null 2>&1
  "$ttv" eval "$work/$name" --labels "$work/$name/labels_2d.csv" --results "$work/$name.jsonl" > "$work/$name.2d.json"
  "$ttv" eval "$work/$name" --results "$work/$name.jsonl" > "$work/$name.3d.json"
  /usr/bin/python3 - "$name" "$work/$name.2d.json" "$work/$name.3d.json" <<'PY'
import json, sys
name, two, three = sys.argv[1], json.load(open(sys.argv[2]))["overall"], json.load(open(sys.argv[3]))
b = three.get("bounces") or {}
def f(x, scale=1.0, digits=1):
    return "-" if x is None else f"{x * scale:.{digits}f}"
print(f"{name:<16} {two['visible_frames']:>8} {f(two['recall_3px'], 100):>7}% {f(two['recall_6px'], 100):>7}% "
      f"{f(two['median_err_px'], 1, 2):>8} {two['fp_per_frame']:>10.4f} | {b.get('bounces', 0):>7} "
      f"{f(b.get('recall'), 100):>6}% {f((b.get('position_error_m') or {}).get('median'), 1000):>9} "
      f"{f((b.get('speed_in_error') or {}).get('median'), 100):>8}% {f((b.get('speed_out_error') or {}).get('median'), 100):>8}% "
      f"{b.get('false_bounces', 0):>6}")
PY
done
