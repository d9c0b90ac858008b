# ttvision server configuration (ttvision serve --config FILE; this file is the default).
# Every key is optional; the values below are the defaults. `ttvision config check` validates a
# file and `ttvision config show` prints the effective configuration.

log_level: info            # trace | debug | info | warning | error | off

server:
  host: 0.0.0.0            # address to listen on
  port: 8080               # HTTP (dashboard, REST) and WebSocket port
  web_root: web/dist       # the dashboard's built files
  token: ""                # control-endpoint token; empty: generated at start and logged

source:
  type: sim                # sim | dataset | aravis | video | images | replay
  scenario: rally          # simulated rig: scenario name or file
  rig: corners4            # simulated rig preset (corners4 | parallel2) or a rig.yaml path
  path: ""                 # dataset folder, video, image folder or recording (other types)
  seed: 1                  # simulator seed
  image_width: 480         # simulated rig image size (5:4). 480x384 renders a 4-camera frame
  image_height: 384        # set in ~1.2 ms: ~17 % of two cores at 150 fps, the rest for the pipeline

ball:                      # the ball pipeline (server/pipeline/pipeline_config.h lists every key)
  roi: true                # search around the track's prediction first, full frame when it misses
  threads: 2               # cameras detected in parallel
  detector:
    colour: orange         # orange | white
    colour_space: ycbcr    # ycbcr | hsv (gates on the difference from the background)
    centre_method: moments # moments | seed_lsq | fit_ellipse | ams | direct
    shadow_correction: true  # report the streak's leading end (the ball at the end of exposure)
    cr_min: 9.0            # Cr of the background difference, 8-bit units
    min_radius_px: 2.0
    max_radius_px: 40.0
    coarse_stride: 0       # 0: 4 px from 960 px wide, else 2
    background_slices: 64  # background rows refreshed per frame: every 64th
  fusion:
    pixel_sigma: 0.3       # detection noise for the covariance, px
    max_reprojection_px: 2.5  # a camera farther than this from the fused ball is dropped
  tracker:
    bounce_model: physical # physical | linear (bounce_coefficients: FILE from `ttvision fit-bounce`)
    table_restitution: 0.89
    table_friction: 0.25
    drag_kd: 3.77e-4       # kg/m
    magnus_km: 4.86e-6     # kg/rad
    estimate_spin: true
    forecast:
      path_horizon_s: 1.0  # predicted path length (every path_step_s = 0.01 s)
      hitting_plane_x: 1.5 # the robot's hitting plane x = const, m
