# A checkerboard (9x7 squares of 40 mm) moved through the volume: held still, then moved, for
# the calibration issue. `board: charuco` gives a 7x5 ChArUco board (50 mm squares, DICT_4X4_50).
type: calibration_board
board: checkerboard        # checkerboard | charuco
board_hold_s: 0.4
duration_s: 20
seed: 5
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 150
  exposure_s: 0.004
render:
  noise_sigma: 2.0
