# The secured deployment in containers: the router (QUIC, login, access control), the
# coordinator, a scalable agent service and, on demand, the sim bridge. From deploy/:
#
#   ./certs/make-dev-certs.sh -o secrets --fleet                     # once: CA, certificates, users
#   ./zenoh/make-router-config.sh --certs secrets --path-prefix /etc/perimeter/certs -o secrets/router.json5
#   ./zenoh/make-client-configs.sh --certs secrets --out secrets/zenoh
#   sudo chown -R 10001:10001 secrets                                # the containers' user
#   docker compose up -d --build --scale agent=5
#   docker compose run --rm sim                                      # a simulated run, then its report
#   docker compose run --rm status                                   # roster, leases, alarms
#
# Replicas of one service are interchangeable (compose gives them no index), so the agents
# share the `fleet` identity, and each takes its hostname (the container's name) as its
# defender id. The router then stops an agent from forging an intruder sample, a lease or a
# plan, but not one fleet member from speaking for another: for that per-defender guarantee
# give each robot its own user (docs/deploy.md: systemd units, the Kubernetes StatefulSet).
#
# Settings (environment or .env): PERIMETER_IMAGE, PERIMETER_PORT, PERIMETER_SITE,
# PERIMETER_SCENARIO, PERIMETER_MAX_SPEED, PERIMETER_GUARD, RUST_LOG.
name: perimeter

x-perimeter: &perimeter
  image: ${PERIMETER_IMAGE:-perimeter:dev}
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
      RUST_LOG: ${RUST_LOG:-info}
    ports:
      - "${PERIMETER_PORT:-7447}:7447/udp"
      - "${PERIMETER_PORT:-7447}:7447/tcp"
    volumes:
      - ./secrets:/etc/perimeter/certs:ro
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
      - ./secrets/ca.pem:/etc/perimeter/certs/ca.pem:ro
      - ./secrets/zenoh/client-coordinator.json5:/etc/perimeter/zenoh/client.json5:ro
    healthcheck:
      # Healthy when it answers a status query through the router.
      test:
        ["CMD", "perimeter", "status", "--timeout", "3", "-c", "/etc/perimeter/zenoh/client.json5",
         "--site", "${PERIMETER_SITE:-default}"]
      interval: 10s
      timeout: 8s
      start_period: 10s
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
      - ./secrets/ca.pem:/etc/perimeter/certs/ca.pem:ro
      - ./secrets/zenoh/client-fleet.json5:/etc/perimeter/zenoh/client.json5:ro
    # SIGTERM: the agent announces that it leaves and the coordinator re-plans at once.
    stop_grace_period: 5s

  sim:
    <<: *client
    profiles: [tools]
    restart: "no"
    depends_on:
      coordinator:
        condition: service_healthy
    command:
      ["sim", "/etc/perimeter/scenario.toml", "-c", "/etc/perimeter/zenoh/client.json5",
       "--site", "${PERIMETER_SITE:-default}", "--ready-timeout", "120"]
    volumes:
      - ${PERIMETER_SCENARIO:-./scenarios/paper-fleet.toml}:/etc/perimeter/scenario.toml:ro
      - ./secrets/ca.pem:/etc/perimeter/certs/ca.pem:ro
      - ./secrets/zenoh/client-sim.json5:/etc/perimeter/zenoh/client.json5:ro

  status:
    <<: *client
    profiles: [tools]
    restart: "no"
    command: ["status", "-c", "/etc/perimeter/zenoh/client.json5", "--site", "${PERIMETER_SITE:-default}"]
    volumes:
      - ./secrets/ca.pem:/etc/perimeter/certs/ca.pem:ro
      - ./secrets/zenoh/client-observer.json5:/etc/perimeter/zenoh/client.json5:ro
