# 50 static racket poses held by a robot arm (no player), as the racket seed paper's KUKA test
# (section 4.1): for the racket pose error figures.
type: racket_poses
racket_poses: 50
pose_hold_s: 0.2
seed: 4
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 150
  exposure_s: 0.004
