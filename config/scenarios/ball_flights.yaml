# The robot's balls only (speeds 4-9 m/s, spin up to 120 rad/s): bounces, the net, balls off the
# table. For ball detection, localisation, tracking and bounce-coefficient fits.
type: ball_flights
duration_s: 30
seed: 3
launch_speed_min_mps: 4
launch_speed_max_mps: 9
launch_spin_max_rad_s: 120
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 150
  exposure_s: 0.004
  time_offset_max_s: 0.003
render:
  distractors: true
