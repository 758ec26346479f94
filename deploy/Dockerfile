# Hotfire's container image: hotfired (the gRPC service), hotfire-health-probe, the `hotfire`
# command-line tool and hotfire-dashboard, on Debian 12, installed from Hotfire's own Debian
# packages, so that the image's test (deploy/container/test-image.sh) also tests the packages.
# docs/container.md says how to build, run and configure it; deploy/container/build-image.sh
# builds it with buildah (no Docker engine needed) and deploy/container/test-image.sh runs it.
#
# Two stages: `build` has the -dev packages, the compiler and npm, and makes the three .deb
# packages with CPack (cmake/HotfirePackaging.cmake, as scripts/build-packages.sh does); the
# runtime stage apt-get installs them, which pulls exactly the runtime libraries their Depends
# (computed by dpkg-shlibdeps) name, and runs as uid 10001.
#
# Build with the Docker format (buildah ... --format docker): the OCI format has no HEALTHCHECK.
ARG DEBIAN_IMAGE=docker.io/library/debian:bookworm

FROM ${DEBIAN_IMAGE} AS build
# The build's packages first (scripts/install-deps.sh --build-only: no test, browser or plotting
# packages; dpkg-dev and file for CPack), then uPlot for the page (npm ci from its lock file), so
# that both layers stay cached while only the sources change. Where the npm registry is reached
# through a TLS-inspecting proxy, the builder passes its CA bundle as the secret ca_bundle
# (build-image.sh does): it is mounted for that one step and is in no layer of the image.
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh --build-only
COPY clients/dashboard/web/package.json clients/dashboard/web/package-lock.json /src/clients/dashboard/web/
RUN --mount=type=secret,id=ca_bundle \
    if [ -f /run/secrets/ca_bundle ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/ca_bundle; fi \
 && cd /src/clients/dashboard/web && npm ci --ignore-scripts --no-audit --no-fund
# Then the sources, a Release build without tests or benchmarks, and cpack. JOBS bounds the
# compile's parallelism (the default 2 suits a small shared machine). ccache's folder is a build
# cache mount: a rebuild after a source change (or a change of the docs the packages ship)
# recompiles only what changed.
COPY . /src
ARG JOBS=2
RUN --mount=type=cache,target=/root/.cache/ccache \
    export CCACHE_DIR=/root/.cache/ccache CCACHE_BASEDIR=/src \
 && cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
          -DHOTFIRE_BUILD_TESTS=OFF -DHOTFIRE_BUILD_BENCHMARKS=OFF \
 && nice -n 10 cmake --build /build -j"${JOBS}" \
 && cd /build && cpack -G DEB -B /packages && rm -rf /packages/_CPack_Packages \
 && install -D -m 0755 /src/deploy/container/entrypoint.sh /out/usr/local/bin/hotfire-entrypoint \
 && install -D -m 0755 /src/deploy/container/healthcheck.sh /out/usr/local/bin/hotfire-healthcheck

FROM ${DEBIAN_IMAGE}
# The service user first, with the image's fixed uid/gid 10001 (deploy/k8s/ and compose run as
# it): the packages' postinst keeps an existing `hotfire` user. Then Hotfire's three packages
# with what their Depends name (gRPC, protobuf, Abseil, prometheus-cpp, civetweb, OpenSSL,
# SQLite, ...), and ca-certificates: the probe and the dashboard verify remote TLS peers against
# the system's roots when no CA file is given. The dashboard serves plain HTTP: HTTPS is nginx's
# in front of it (deploy/nginx/dashboard.conf).
COPY --from=build /packages/ /tmp/hotfire-packages/
RUN groupadd --system --gid 10001 hotfire \
 && useradd --system --uid 10001 --gid 10001 --home-dir /nonexistent --no-create-home \
            --shell /usr/sbin/nologin hotfire \
 && apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      /tmp/hotfire-packages/hotfire_*.deb /tmp/hotfire-packages/hotfired_*.deb \
      /tmp/hotfire-packages/hotfire-dashboard_*.deb ca-certificates \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb /tmp/hotfire-packages \
 && mkdir -p /etc/hotfire/tenants /etc/hotfire/flags \
 && install -d -o 10001 -g 10001 -m 0750 /var/lib/hotfire
COPY --from=build /out/usr/local /usr/local

# The commit and time of the build (build-image.sh passes them; the context has no .git).
ARG HOTFIRE_REVISION=unknown
ARG HOTFIRE_CREATED=unknown
LABEL org.opencontainers.image.title="hotfire" \
      org.opencontainers.image.revision="${HOTFIRE_REVISION}" \
      org.opencontainers.image.created="${HOTFIRE_CREATED}" \
      org.opencontainers.image.description="Hotfire: model-based detection of small faults on rocket-engine test benches (hotfired gRPC service, health probe, CLI, web dashboard)" \
      org.opencontainers.image.version="0.1.0" \
      org.opencontainers.image.vendor="Hotfire" \
      org.opencontainers.image.base.name="docker.io/library/debian:bookworm" \
      org.opencontainers.image.documentation="docs/container.md"

# gRPC (hotfired), Prometheus /metrics (hotfired), the dashboard's page (hotfire-dashboard).
EXPOSE 50051 9464 8080
# Mounted by the operator (bind mounts or secrets, read-only): the tenants file (token hashes
# only) at /etc/hotfire/tenants/tenants.json, TLS material under /etc/hotfire/tls, a flag file
# under /etc/hotfire/flags. No VOLUME: it would leave an anonymous volume behind every container
# for folders that hold nothing of the container's own.
USER 10001:10001
# Liveness through grpc.health.v1 (`hotfire.liveness`: SERVING while draining too, so a draining
# instance is not restarted). hotfire-healthcheck finds the port from HOTFIRE_LISTEN and maps the
# probe's exit code 2 (unreachable) to 1, as Docker reserves 2.
HEALTHCHECK --interval=10s --timeout=5s --start-period=20s --retries=3 CMD ["/usr/local/bin/hotfire-healthcheck"]
# SIGTERM drains (docs/operations.md): give `docker/podman stop` a timeout above --drain_timeout_s.
STOPSIGNAL SIGTERM
# hotfired with the container's defaults (all interfaces, metrics on 9464, the mounted tenants
# file), then HOTFIRE_<FLAG> environment variables, then the command's arguments: later wins.
ENTRYPOINT ["/usr/local/bin/hotfire-entrypoint"]
CMD []
