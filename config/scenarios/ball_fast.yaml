# Issue 4's main accuracy case: the robot's balls at 4-15 m/s (spin up to 120 rad/s) seen by the
# four-camera corner rig, 1280x1024 at 150 fps, 4 ms exposure, synchronised cameras, sensor noise,
# exposure drift and the distractors on. `ttvision simulate --scenario ball_fast` then
# `ttvision process` and `ttvision eval` give the README's ball figures.
type: ball_flights
duration_s: 12
seed: 5
launch_speed_min_mps: 4
launch_speed_max_mps: 15
launch_spin_max_rad_s: 120
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 150
  exposure_s: 0.004
  time_offset_max_s: 0
render:
  noise: true
  distractors: true
