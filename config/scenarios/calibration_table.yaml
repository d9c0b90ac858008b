# The table step alone (calibration_board.yaml has the whole session): the board laid flat,
# printed face up, at each placement in turn, held 2 x board_hold_s (registers the table frame:
# cam_from_table). A placement puts the pattern's centre at (x_m, y_m) on the surface, board x
# along table +x turned by yaw_deg about +z, board z down into the table; the printed face is
# board_thickness_m above the surface (calib::TablePlacement).
type: calibration_board
calibration_mode: table
board: checkerboard        # checkerboard | charuco
board_hold_s: 0.4
table_placements:
  - {x_m: -0.685, y_m: 0.0, yaw_deg: 0}
board_thickness_m: 0.003
seed: 5
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 5            # four still frames a placement: 3.2 s, 15 frames
  exposure_s: 0.004
render:
  noise_sigma: 2.0
