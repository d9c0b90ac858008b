# ttvision server image. Build from the repository root:
#   docker build -f docker/Dockerfile -t ttvision .
# Packages come from scripts/packages.txt, the same list scripts/setup.sh installs.

FROM debian:bookworm AS build
COPY scripts/packages.txt /tmp/packages.txt
RUN apt-get update \
 && awk '$1 == "build" { print $2 }' /tmp/packages.txt \
    | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DTESTS_ENABLED=OFF \
 && ninja -C /build -j2 ttvision

FROM debian:bookworm
COPY scripts/packages.txt /tmp/packages.txt
RUN apt-get update \
 && awk '$1 == "run" { print $2 }' /tmp/packages.txt \
    | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --create-home --home-dir /var/lib/ttvision ttvision \
 && mkdir -p /var/lib/ttvision/recordings /etc/ttvision \
 && chown -R ttvision /var/lib/ttvision
COPY --from=build /build/bin/ttvision /usr/local/bin/ttvision
COPY config/ /etc/ttvision/
USER ttvision
WORKDIR /var/lib/ttvision
VOLUME ["/etc/ttvision", "/var/lib/ttvision/recordings"]
EXPOSE 8080
ENTRYPOINT ["ttvision"]
# Beyond loopback every endpoint needs the token: pass -e TTVISION_TOKEN=..., or read the generated
# one from the log.
CMD ["serve", "--config", "/etc/ttvision/ttvision.yaml", "--host", "0.0.0.0"]
