# The calibration issue's board session on the corners4 rig, in one timeline (calibration_mode
# full): intrinsics (intrinsics_views poses close in front of each camera in turn, filling 35-70 %
# of its image width, spread over a 3x3 grid of the image up to its borders, tilted up to 45
# degrees), extrinsics (extrinsics_views poses above the table, each seen whole by two cameras
# or more), then the table (the board laid flat, printed face up, at each placement). Each pose
# is held still for board_hold_s, then the board moves for as long (up, over and down again where
# a straight move would cut the table or the net; a table placement is held twice as long); the
# duration follows the plan. The dataset gets calibration_plan.csv (README).
# A checkerboard of 10x7 squares of 60 mm (9x6 inner corners, the top-left square black), printed
# on one side; `board: charuco` gives a 7x5 ChArUco board (50 mm squares, 37 mm DICT_4X4_50
# markers). One mode each: calibration_intrinsics, calibration_extrinsics, calibration_table.
type: calibration_board
calibration_mode: full     # intrinsics | extrinsics | table | full
board: checkerboard        # checkerboard | charuco
board_hold_s: 0.4
board_cameras: []          # the cameras to calibrate (empty: all)
intrinsics_views: 14       # per camera
extrinsics_views: 24
table_placements:          # the pattern's centre on the surface; board x = table +x turned by yaw
  - {x_m: -0.685, y_m: 0.0, yaw_deg: 0}
board_thickness_m: 0.003   # the printed face above the surface when laid flat
seed: 5
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 5            # two still frames a pose (a calibration needs no more): 72 s, 359 frames
  exposure_s: 0.004
render:
  noise_sigma: 2.0
