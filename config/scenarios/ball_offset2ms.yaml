# As ball_fast, with the ball cameras 2 ms apart: cam1 and cam3 end their exposures 2 ms after
# cam0 and cam2. Same rig, speeds and rendering.
type: ball_flights
duration_s: 12
seed: 6
launch_speed_min_mps: 4
launch_speed_max_mps: 15
launch_spin_max_rad_s: 120
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 150
  exposure_s: 0.004
  time_offsets_s: [0, 0.002, 0, 0.002]
render:
  noise: true
  distractors: true
