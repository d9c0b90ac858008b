# ttvision with Docker Compose, from the repository root:
#   TTVISION_TOKEN=$(openssl rand -hex 16) docker compose -f docker/compose.yaml up --build
# Dashboard: http://HOST:8080/ (sign in with the token). The simulated rig is the default source;
# for GigE Vision cameras use network_mode: host (GigE discovery and streaming need the host's
# network) and set source.type: aravis in config/ttvision.yaml.
services:
  ttvision:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: ttvision:latest
    restart: unless-stopped
    ports:
      - "8080:8080"
    environment:
      TTVISION_TOKEN: ${TTVISION_TOKEN:?set TTVISION_TOKEN (the control token)}
    volumes:
      - ../config:/etc/ttvision:ro
      - recordings:/var/lib/ttvision/recordings
      - calibration:/var/lib/ttvision/calibration
    healthcheck:
      test: ["CMD-SHELL", "bash -c 'exec 3<>/dev/tcp/127.0.0.1/8080 && printf \"GET /healthz HTTP/1.0\\r\\n\\r\\n\" >&3 && grep -q ok <&3'"]
      interval: 10s
      timeout: 3s
      start_period: 30s
    stop_signal: SIGTERM
    stop_grace_period: 20s   # a running recording is finalised on SIGTERM

volumes:
  recordings:
  calibration:
