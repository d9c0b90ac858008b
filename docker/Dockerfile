# ttvision server image: the server and the dashboard, run as a non-root user. From the
# repository root:
#   docker build -f docker/Dockerfile -t ttvision .
#   docker compose -f docker/compose.yaml up
# Packages come from scripts/packages.txt, the same list scripts/setup.sh installs
# (tests/docker/docker_test.py checks that the two agree).

FROM debian:bookworm AS build
COPY scripts/packages.txt /tmp/packages.txt
# The build packages, and Debian's nodejs and npm for the dashboard (the "node" lines).
RUN apt-get update \
 && awk '$1 == "build" { print $2 } $1 == "node" { print ($2 == "node" ? "nodejs" : $2) }' /tmp/packages.txt \
    | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# The dashboard's npm folders (the "npm" lines), then the server and the dashboard.
RUN awk '$1 == "npm" { print $2 }' /tmp/packages.txt \
    | xargs -I{} sh -c 'cd {} && npm ci --no-audit --no-fund --loglevel=error' \
 && cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DTESTS_ENABLED=OFF -DWEB_ENABLED=ON \
 && ninja -C /build -j2 ttvision web

FROM debian:bookworm
COPY scripts/packages.txt /tmp/packages.txt
RUN apt-get update \
 && awk '$1 == "run" { print $2 }' /tmp/packages.txt \
    | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --create-home --home-dir /var/lib/ttvision ttvision \
 && mkdir -p /var/lib/ttvision/recordings /var/lib/ttvision/calibration /etc/ttvision \
 && chown -R ttvision /var/lib/ttvision
COPY --from=build /build/bin/ttvision /usr/local/bin/ttvision
# Found by the server beside its binary (<prefix>/share/ttvision/web).
COPY --from=build /src/web/dist/ /usr/local/share/ttvision/web/
COPY config/ /etc/ttvision/
# Scenarios, models and presets named as config/... resolve here.
ENV TTVISION_CONFIG_DIR=/etc/ttvision
USER ttvision
# recordings/ and calibration/rig.yaml are relative to the working folder: both on volumes.
WORKDIR /var/lib/ttvision
VOLUME ["/etc/ttvision", "/var/lib/ttvision/recordings", "/var/lib/ttvision/calibration"]
EXPOSE 8080
# GET /healthz with bash alone (the image has no curl).
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s \
  CMD bash -c 'exec 3<>/dev/tcp/127.0.0.1/8080 && printf "GET /healthz HTTP/1.0\r\n\r\n" >&3 && grep -q "\"ok\"" <&3'
ENTRYPOINT ["ttvision"]
# Beyond loopback every endpoint needs the token: pass -e TTVISION_TOKEN=..., or read the generated
# one from the log.
CMD ["serve", "--config", "/etc/ttvision/ttvision.yaml", "--host", "0.0.0.0"]
