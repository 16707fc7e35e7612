# The secured deployment in containers: the router (QUIC, login, access control), the
# coordinator, the agents and, on demand, the sim bridge and `perimeter status`, every container
# with its own address on the project's private bridge network.
#
# The secured paper fleet, one command from the repository root (docs/deploy.md, "Containers"):
#
#   deploy/compose-up.sh                      # PKI, configs, image, router, coordinator, d1..d9
#   docker compose -f deploy/compose.yaml run --rm sim --json       # a real-time run, its report
#   docker compose -f deploy/compose.yaml run --rm status --json    # roster, leases, alarms
#
# compose-up.sh writes one service per defender of the scenario, each with its own parameters
# and its own login, into an override file (secrets/compose.fleet.yaml), and its settings into
# deploy/.env, which compose reads. Extra arguments of `run --rm sim` and `run --rm status` are
# added to their command lines (e.g. `--lockstep`, `--duration 4`, `-e quic/perimeter-router-2:7447`).
#
# Without compose-up.sh, `docker compose up -d --scale agent=5` runs interchangeable agents of
# the `agent` service below: compose gives replicas no index, so they share the `fleet` login and
# each takes its hostname (the container's name) as its defender id. The router then stops an
# agent from forging an intruder sample, a lease or a plan, but not one fleet member from
# speaking for another: the per-defender services of compose-up.sh have that guarantee.
#
# Settings (environment or .env): PERIMETER_IMAGE, PERIMETER_SECRETS (default ./secrets),
# PERIMETER_BIND and PERIMETER_PORT (where the router is published), PERIMETER_SITE,
# PERIMETER_SCENARIO, PERIMETER_USER (the containers' uid:gid, default the image's 10001:10001),
# PERIMETER_MAX_SPEED, PERIMETER_GUARD (the scaled agents'), RUST_LOG.
#
# Works with `docker compose` (v2) and with Debian 12's `docker-compose` 1.29 alike, so it uses
# neither a top-level `name:` nor `include:`; the project is named by COMPOSE_PROJECT_NAME (which
# compose-up.sh writes into .env) or else after this directory.

x-perimeter: &perimeter
  image: ${PERIMETER_IMAGE:-perimeter:dev}
  user: ${PERIMETER_USER:-10001:10001}
  restart: unless-stopped
  read_only: true
  cap_drop: [ALL]
  security_opt: ["no-new-privileges:true"]

x-client-environment: &client-environment
  RUST_LOG: ${RUST_LOG:-info}
  # The image's health check: the router accepts connections.
  PERIMETER_HEALTH_HOST: perimeter-router

x-client: &client
  <<: *perimeter
  depends_on:
    router:
      condition: service_healthy
  environment:
    <<: *client-environment

services:
  router:
    <<: *perimeter
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    command: ["router", "-c", "/etc/perimeter/certs/router.json5"]
    environment:
      # The probe below opens a TCP connection and closes it without a TLS handshake, which
      # zenoh's TLS listener would log as a warning every time.
      RUST_LOG: ${RUST_LOG:-info,zenoh_link_tls=error}
    # Probed every 2 s, so that the clients, which wait for it, start soon after it listens.
    healthcheck:
      test: ["CMD", "/bin/bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/7447"]
      interval: 2s
      timeout: 2s
      start_period: 20s
      retries: 3
    ports:
      - "${PERIMETER_BIND:-0.0.0.0}:${PERIMETER_PORT:-7447}:7447/udp"
      - "${PERIMETER_BIND:-0.0.0.0}:${PERIMETER_PORT:-7447}:7447/tcp"
    volumes:
      - ${PERIMETER_SECRETS:-./secrets}:/etc/perimeter/certs:ro
    networks:
      default:
        aliases: [perimeter-router]

  coordinator:
    <<: *client
    command:
      ["coordinator", "/etc/perimeter/scenario.toml", "-c", "/etc/perimeter/zenoh/client.json5",
       "--site", "${PERIMETER_SITE:-default}"]
    volumes:
      - ${PERIMETER_SCENARIO:-./scenarios/paper-fleet.toml}:/etc/perimeter/scenario.toml:ro
      - ${PERIMETER_SECRETS:-./secrets}/ca.pem:/etc/perimeter/certs/ca.pem:ro
      - ${PERIMETER_SECRETS:-./secrets}/zenoh/client-coordinator.json5:/etc/perimeter/zenoh/client.json5:ro
    healthcheck:
      # Healthy when it answers a status query through the router.
      test:
        ["CMD", "perimeter", "status", "--timeout", "3", "-c", "/etc/perimeter/zenoh/client.json5",
         "--site", "${PERIMETER_SITE:-default}"]
      interval: 5s
      timeout: 8s
      start_period: 30s
      retries: 3

  agent:
    <<: *client
    # No --id: the agent takes $HOSTNAME, the container's own name.
    command: ["agent", "-c", "/etc/perimeter/zenoh/client.json5", "--site", "${PERIMETER_SITE:-default}"]
    environment:
      <<: *client-environment
      PERIMETER_MAX_SPEED: ${PERIMETER_MAX_SPEED:-8.5}
      PERIMETER_GUARD: ${PERIMETER_GUARD:-0.5}
    volumes:
      - ${PERIMETER_SECRETS:-./secrets}/ca.pem:/etc/perimeter/certs/ca.pem:ro
      - ${PERIMETER_SECRETS:-./secrets}/zenoh/client-fleet.json5:/etc/perimeter/zenoh/client.json5:ro
    # SIGTERM: the agent announces that it leaves and the coordinator re-plans at once.
    stop_grace_period: 5s

  # The tools: the whole command is the entrypoint, so that `run --rm sim ARGS...` adds ARGS.
  sim:
    <<: *client
    profiles: [tools]
    restart: "no"
    depends_on:
      coordinator:
        condition: service_healthy
    entrypoint:
      ["perimeter", "sim", "/etc/perimeter/scenario.toml", "-c", "/etc/perimeter/zenoh/client.json5",
       "--site", "${PERIMETER_SITE:-default}", "--ready-timeout", "120"]
    command: []
    volumes:
      - ${PERIMETER_SCENARIO:-./scenarios/paper-fleet.toml}:/etc/perimeter/scenario.toml:ro
      - ${PERIMETER_SECRETS:-./secrets}/ca.pem:/etc/perimeter/certs/ca.pem:ro
      - ${PERIMETER_SECRETS:-./secrets}/zenoh/client-sim.json5:/etc/perimeter/zenoh/client.json5:ro

  status:
    <<: *client
    profiles: [tools]
    restart: "no"
    entrypoint: ["perimeter", "status", "-c", "/etc/perimeter/zenoh/client.json5", "--site", "${PERIMETER_SITE:-default}"]
    command: []
    volumes:
      - ${PERIMETER_SECRETS:-./secrets}/ca.pem:/etc/perimeter/certs/ca.pem:ro
      - ${PERIMETER_SECRETS:-./secrets}/zenoh/client-observer.json5:/etc/perimeter/zenoh/client.json5:ro

networks:
  # The project's own bridge network: each container has its own address on it, and only the
  # router's port is published on the host.
  default:
    driver: bridge
