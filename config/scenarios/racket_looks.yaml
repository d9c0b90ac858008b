# Issue 26's domain randomisation: static racket poses as racket_poses, each pose with the next
# of the standard racket looks (sim/racket_look.h: blade sizes and shapes, no or a wide wooden
# edge, edge tape, pink/blue/green/violet rubber, dark or flared handles, over- and
# underexposure, warm and cool white balance, defocus, light from the side, a dim light, a glossy
# rubber). `ttvision eval` reports the racket's
# figures per look (racket.by_look).
type: racket_poses
racket_poses: 110          # 5 poses per look
pose_hold_s: 0.1
seed: 26
racket_looks: [all]        # or a list of names, e.g. [nominal, pink, tape_black]
rig:
  preset: corners4
  image_width: 1280
  image_height: 1024
  frame_rate: 150
  exposure_s: 0.004
