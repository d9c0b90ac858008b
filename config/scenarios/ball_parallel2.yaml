# As ball_fast, seen by the two-camera parallel rig behind the robot (0.4 m baseline, f 1200 px).
type: ball_flights
duration_s: 12
seed: 7
launch_speed_min_mps: 4
launch_speed_max_mps: 15
launch_spin_max_rad_s: 120
rig:
  preset: parallel2
  image_width: 1280
  image_height: 1024
  frame_rate: 150
  exposure_s: 0.004
  time_offset_max_s: 0
render:
  noise: true
  distractors: true
