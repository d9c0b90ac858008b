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
