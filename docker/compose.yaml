# pealab in a container: the server on 0.0.0.0:8080 inside (so a token is required), published on
# the host's loopback only, the database on a named volume, the token as a compose secret.
#
#   head -c 32 /dev/urandom | base64 > docker/pealab.token     # once; never commit it
#   docker compose -f docker/compose.yaml up --build -d
#   curl -s localhost:8080/api/health
#
# To serve the lab network, publish "8080:8080" instead (the token already guards it).
services:
  pealab:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: pealab:0.1.0
    command: ["./build/pealab", "serve", "--listen", "0.0.0.0:8080", "--db", "/data/pealab.db",
              "--token-file", "/run/secrets/pealab_token", "--workers", "2"]
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - pealab-data:/data
    secrets:
      - pealab_token
    stop_signal: SIGTERM     # drains: running runs stop and are stored
    stop_grace_period: 30s
    restart: unless-stopped

secrets:
  pealab_token:
    file: ./pealab.token

volumes:
  pealab-data:
