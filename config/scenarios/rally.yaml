# The robot's balls bounce on the player's half; the player returns each with one of the five
# strokes (balanced). The default live scene of `ttvision serve`.
type: rally                # rally | strokes | ball_flights | racket_poses | calibration_board
duration_s: 20
seed: 1
player: club               # club | pro | junior | tall | penhold | lefty | looper | compact | veteran
# strokes: [top_spin, back_spin]   # a subset of counter_hit left_spin right_spin top_spin back_spin

rig:
  preset: corners4         # corners4 | parallel2
  image_width: 1280        # 5:4 presets: 1280x1024, 640x512, 320x256
  image_height: 1024
  frame_rate: 150
  exposure_s: 0.004
  time_offset_max_s: 0.003 # cameras are not synchronised: offsets up to 3 ms against cam0
  timestamp_jitter_s: 0.00002
  drop_probability: 0.002

render:
  motion_samples: 8        # sub-frame samples over the exposure (motion blur)
  noise: true
  noise_sigma: 2.5         # DN
  exposure_drift: 0.06     # auto-exposure swing
  white_balance_drift: 0.03
  distractors: true        # an orange ball basket and a red chair off the table
  ball_color: orange       # orange | white
  bayer: false             # BayerRG8 output, as industrial cameras deliver

physics:
  bounce_model: physical   # physical | linear (the ball seed paper's Table 2 model)
  table_restitution: 0.89
  table_friction: 0.25
  rubber_restitution: 0.80
  rubber_friction: 0.60
