# The extrinsics step alone (calibration_board.yaml has the whole session): 24 board poses in the
# volume above the table (centre x in [-1.6, 1.6], y in [-0.7, 0.7], z in [0.1, 0.9] m), each
# facing a pair of cameras in turn and seen whole by both (view angle under 60 degrees, at least
# 1 % of the image), so that every camera is in several poses and the ball cameras are linked
# to the racket cameras.
type: calibration_board
calibration_mode: extrinsics
board: checkerboard        # checkerboard | charuco
board_hold_s: 0.4
board_cameras: []          # empty: all
extrinsics_views: 24
seed: 5
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 5            # two still frames a pose: 23.6 s, 117 frames
  exposure_s: 0.004
render:
  noise_sigma: 2.0
