# Issue 19's hard case: one camera filming a rally as match broadcasts do (rig preset broadcast1:
# an elevated side view, 1280x720 at 25 fps, a 1/50 s shutter), a white ball about 5 px across
# drawn as 10-40 px streaks, the player's white shirt, sleeves and shoes moving near it, and
# H.264 compression. `ttvision simulate --scenario ball_broadcast`, then `ttvision process` and
# `ttvision eval` give the README's one-camera figures (2D recall, monocular bounces).
# --fps 60 / 120 / 240 give phone and action-camera rates (the shutter stays half a frame).
type: rally
duration_s: 20
seed: 19
player: club

rig:
  preset: broadcast1
  image_width: 1280        # 16:9: 1280x720, 640x360, 320x180
  image_height: 720
  frame_rate: 25
  exposure_s: 0.02
  timestamp_jitter_s: 0.00002

render:
  motion_samples: 16
  noise: true
  noise_sigma: 2.5
  exposure_drift: 0.04
  white_balance_drift: 0.02
  distractors: true
  ball_color: white
  white_clothes: true      # shirt, sleeves and shoes ball-white
  compression: h264        # none | jpeg | h264 (h264: written datasets only)
  jpeg_quality: 75         # compression jpeg
