# Shadow strokes without a ball, balanced over the five types: training data for the stroke
# classifier (the truth "hit" frame is the swing's peak speed).
type: strokes
duration_s: 60
seed: 2
player: club               # or pro, junior, tall, penhold, lefty, looper, compact, veteran (sim/stroke.h)
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 150
  exposure_s: 0.004
  time_offset_max_s: 0.003
render:
  distractors: true
