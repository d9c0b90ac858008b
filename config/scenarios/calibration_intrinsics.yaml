# The intrinsics step alone (calibration_board.yaml has the whole session): 14 board poses close
# in front of each camera in turn, filling 35-70 % of its image width, over a 3x3 grid of the
# image up to its borders, tilted up to 45 degrees; calibration_plan.csv names the camera of
# each pose.
type: calibration_board
calibration_mode: intrinsics
board: checkerboard        # checkerboard | charuco
board_hold_s: 0.4
board_cameras: []          # empty: all
intrinsics_views: 14
seed: 5
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 5            # two still frames a pose: 44.8 s, 223 frames
  exposure_s: 0.004
render:
  noise_sigma: 2.0
