# ttvision server configuration (ttvision serve --config FILE; this file is the default).
# Every key is optional; the values below are the defaults. `ttvision config check` validates a
# file and `ttvision config show` prints the effective configuration.

log_level: info            # trace | debug | info | warning | error | off

server:
  # Address to listen on. On loopback (127.0.0.1) GETs are open and POST/PATCH/DELETE need the
  # token; on any other address (0.0.0.0 for a coach's tablet on the LAN) every endpoint, /ws and
  # downloads included, needs it: a browser trades it once for a session cookie (POST /api/session).
  host: 127.0.0.1
  port: 8080               # HTTP (dashboard, REST) and WebSocket port; 0 picks a free one
  web_root: web/dist       # the dashboard's built files
  token: ""                # control token; empty: TTVISION_TOKEN, else generated and printed once
  recordings_dir: recordings  # where POST /api/recordings writes (relative to the working folder)
  threads: 1               # network threads
  max_body_bytes: 65536    # REST bodies; larger: 413
  max_ws_message_bytes: 4096  # a larger inbound WebSocket message closes that client (1009)
  client_queue_bytes: 1048576  # per client and stream topic; older ball/prediction/racket/preview messages are dropped
  client_max_lag_s: 2.0        # and stream messages that waited longer than this for a slow client,
                               # or sent while its answer to the server's ping is this overdue
  client_ping_interval_s: 0.1  # the server pings each client this often to measure its lag (0: off)
  max_connections: 256     # beyond it the longest-waiting idle or slow HTTP connection is closed to make room
  read_timeout_s: 30       # a request must arrive whole within this (slow clients are closed)
  preview_rate_hz: 5       # JPEG camera previews (topic preview), per camera
  max_sync_spread_s: 0.001 # status: clocks in sync while frame sets spread at most this
  preview_width: 320
  preview_quality: 70
  status_interval_s: 1     # /status every this

source:
  type: sim                # sim | dataset | aravis | video | images | replay
  scenario: rally          # simulated rig: scenario name or file
  rig: corners4            # simulated rig preset (corners4 | parallel2) or a rig.yaml path
  path: ""                 # dataset folder, video, image folder or recording (other types)
  seed: 1                  # simulator seed
  image_width: 480         # simulated rig image size (5:4). 480x384 renders a 4-camera frame
  image_height: 384        # set in ~1.2 ms: ~17 % of two cores at 150 fps, the rest for the pipeline
  frame_rate: 0            # simulated rig: 0 keeps the scenario's 150 Hz
  realtime: true           # file sources: paced at their frame rate (false: as fast as processed, nothing dropped)
  loop: true               # file sources start again at their end
  # type aravis: the rig's calibration in `rig: rig.yaml` and one entry per camera, e.g.
  # cameras:
  #   - {name: cam0, address: 192.168.1.10, pixel_format: BayerRG8, exposure_s: 0.002, gain_db: 0,
  #      trigger: free, packet_size: 8000, buffers: 32, roi_width: 0, roi_height: 0, binning: 1}

ball:                      # the ball pipeline (server/pipeline/pipeline_config.h lists every key)
  roi: true                # search around the track's prediction first, full frame when it misses
  threads: 2               # cameras detected in parallel
  detector:
    method: background     # background (colour gates, the simulated rig) | motion (real footage, mono8)
    colour: orange         # orange | white
    colour_space: ycbcr    # ycbcr | hsv (gates on the difference from the background)
    centre_method: moments # moments | seed_lsq | fit_ellipse | ams | direct
    shadow_correction: true  # report the streak's leading end (the ball at the end of exposure)
    cr_min: 9.0            # Cr of the background difference, 8-bit units
    min_radius_px: 2.0
    max_radius_px: 40.0
    coarse_stride: 0       # 0: 4 px from 960 px wide, else 2
    background_slices: 64  # background rows refreshed per frame: every 64th
  monocular:               # one ball camera registered to the table, method motion: bounces (/bounce)
    enabled: true
    before_s: 0.16         # the 2D track's marks fitted before and after a contact
    after_s: 0.2           # (a bounce is published this late)
    max_rms_px: 2.0        # a worse fit is no bounce
  fusion:
    pixel_sigma: 0.3       # detection noise for the covariance, px
    max_reprojection_px: 2.5  # a camera farther than this from the fused ball is dropped
  tracker:
    bounce_model: physical # physical | linear (bounce_coefficients: FILE from `ttvision fit-bounce`)
    table_restitution: 1.0 # fitted to real bounces: `ttvision fit-bounce --flights`
    table_friction: 0.175
    drag_kd: 4.8e-4        # kg/m (fitted to real flights: `ttvision fit-flight`)
    magnus_km: 8.0e-6      # kg/rad (fitted to real flights)
    estimate_spin: true
    forecast:
      path_horizon_s: 1.0  # predicted path length (every path_step_s = 0.01 s)
      hitting_plane_x: 1.5 # the robot's hitting plane x = const, m

calibration:               # sessions over REST (POST /api/calibration) and the calibration in use
  file: calibration/rig.yaml  # the calibration in use (relative to the working folder): a copy of the slot in
                           # use under FILE.slots/ (apply commits a slot atomically, the one before is
                           # kept for POST /api/calibration/rollback). When it exists at start the
                           # pipeline runs on it, not on the source's own.
  max_rms_px: 1.0          # a solution with a larger reprojection RMS is refused
  time_limit_s: 600        # a session still collecting after this long fails (and ends itself)
  auto_capture: true       # keep views by themselves (board found, held still, a new pose)
  intrinsics_views: 12     # per camera, for the intrinsics step
  intrinsics_coverage: 0.5 # fraction of the image's 8x8 cells with a corner, per camera
  extrinsics_views: 10     # board poses seen by two or more cameras
  table_views: 3           # frame sets per placement
  still_px: 0.8            # mean corner motion between two looks for "held still"
  board:                   # the session's board (the simulated rig shows it); a ChArUco board: type charuco, marker_m, dictionary
    type: checkerboard     # checkerboard | charuco
    columns: 10            # squares (9x6 inner corners)
    rows: 7
    square_m: 0.08         # 0.8 x 0.56 m (A1): laid on the table its squares are 8 px at 480x384 (60 mm: 6 px, too small)
  placements:              # where the board is laid flat on the table, printed side up, for the table step
    - {x_m: -0.685, y_m: 0.0, yaw_deg: 0}   # its centre; its x along table +x turned by yaw_deg

racket:                    # the racket pipeline (server/pipeline/pipeline_config.h lists every key)
  enabled: true            # on the cameras whose role is racket or both
  roi: true                # search around the track's prediction first, full frame when it misses
  detector:
    rubber_colour: red     # red | pink | blue | green | violet: the prior of the coloured rubber (or rubber_hue_deg: N)
    learn_colour: true     # try the other colours when this one is not seen; follow the confirmed hue
    hue_half_width_deg: 20 # red rubber: hue within this of 0 degrees (wraps), HSV
    saturation_min: 110    # 0..255
    value_min: 50
    fit: direct            # ellipse fit of the outline: ls | ams | direct (racket seed paper, Table 1)
    bucket_fill: true      # refine the outline by flood fill (eqs. 4-6)
  pose:
    rubber_semi_along_m: 0.088   # the red rubber's outline (the blade's 0.090 x 0.075 less its edge)
    rubber_semi_across_m: 0.0733
    refine: true           # fit the rubber's model to every camera's edge (beyond the paper)
    max_rms_px: 1.5        # a worse fit is no measurement
    learn_shape: true      # the player's rubber outline learnt from confident poses (the priors' centre; see the README)
    paper_fallback: true   # the seed paper's matching when the fit is rejected, near the track
  tracker:
    jerk_psd: 1.0e4        # m^2/s^5, the 15-state Kalman filter's process noise (position)
    normal_accel_psd: 300  # 1/s^3 (normal)
    max_coast_s: 0.1       # predicted through occlusions this long

stroke:                    # online stroke classification (server/stroke/online.h)
  enabled: true            # needs the racket pipeline
  model_path: models/strokes_pose.bin  # the classifier, 10-128-5 on the contact's quantities, relative to this file (models/README.md)
  gate_path: models/strokes_gate.bin   # stroke or not at a swing's peak, 180-64-2 on the 6D window
  gate_threshold: 0.5      # without a ball: classify a swing peak when the gate's p(stroke) >= this
  min_interval_s: 0.5      # never two strokes closer than this (a return swing comes sooner)
  ball_contact_distance_m: 0.5  # a ball leaving within this of the racket triggers at once
  abstain_below: 0.6       # a stroke whose top probability is lower gets no type (STROKE_TYPE_UNSPECIFIED)
