# syntax=docker/dockerfile:1
#
# The `perimeter` binary as a small runtime image: one image for every role (router,
# coordinator, agent, sim bridge, status), chosen by the command, e.g.
#
#   docker build -f deploy/Dockerfile -t perimeter .        # from the repository root
#   docker run --rm perimeter --help
#   docker run --rm perimeter plan /etc/perimeter/scenarios/paper.toml
#
# Configuration as container users expect it: files mounted under /etc/perimeter (the Zenoh
# client or router configuration, the CA, the scenario) and environment variables
# (PERIMETER_AGENT_ID, PERIMETER_MAX_SPEED, PERIMETER_GUARD, RUST_LOG; an agent without an id
# takes its hostname). See deploy/compose.yaml and docs/deploy.md.

ARG RUST_IMAGE=rust:1-slim-bookworm
ARG RUNTIME_IMAGE=debian:bookworm-slim

FROM ${RUST_IMAGE} AS build
WORKDIR /src
COPY . .
# The caches keep the registry and the compiled dependencies between builds.
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin perimeter \
    && install -D -m 0755 target/release/perimeter /out/perimeter

FROM ${RUNTIME_IMAGE} AS runtime
# A fixed, unprivileged user: mounted secrets must be readable by uid 10001.
RUN groupadd --system --gid 10001 perimeter \
    && useradd --system --uid 10001 --gid perimeter --home-dir /var/lib/perimeter --create-home \
       --shell /usr/sbin/nologin perimeter
COPY --from=build /out/perimeter /usr/local/bin/perimeter
COPY scenarios/ /etc/perimeter/scenarios/
COPY deploy/zenoh/client-*.json5 /etc/perimeter/zenoh/
USER 10001:10001
WORKDIR /var/lib/perimeter
ENV RUST_LOG=info
# Zenoh over QUIC, and over TLS for probes and TCP-only networks (the secured router of
# deploy/zenoh/make-router-config.sh).
EXPOSE 7447/udp 7447/tcp
# Healthy when the router this container runs, or talks to, accepts TCP connections on its
# TLS endpoint (a QUIC listener on UDP cannot be probed without a login): the router's own
# port by default; clients set PERIMETER_HEALTH_HOST to the router's name.
# (The coordinator's service in compose.yaml checks more: that it answers `perimeter status`.)
HEALTHCHECK --interval=10s --timeout=5s --start-period=10s --retries=3 \
    CMD ["/bin/bash", "-c", "exec 3<>\"/dev/tcp/${PERIMETER_HEALTH_HOST:-127.0.0.1}/${PERIMETER_HEALTH_PORT:-7447}\""]
ENTRYPOINT ["/usr/local/bin/perimeter"]
CMD ["--help"]
