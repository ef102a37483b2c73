# pealab in a container: the server on 0.0.0.0:8080 inside (so a token is required), published on
# the host's loopback only, the database and the token on a named volume. On the first start the
# server generates the token (mode 0600 on the volume) and prints it once:
#
#   docker compose -f docker/compose.yaml up --build -d
#   docker compose -f docker/compose.yaml logs pealab | grep -A1 'generated an access token'
#   curl -s localhost:8080/api/health
#
# To bring your own token instead, put it in a file the container user (uid 10001) can read with
# mode 0600 and pass `--token-file` pointing at it (e.g. a bind mount); drop --generate-token.
# To serve the lab network, publish "8080:8080" instead (the token already guards it).
services:
  pealab:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: pealab:0.1.0
    command: ["pealab", "serve", "--listen", "0.0.0.0:8080", "--db", "/data/pealab.db",
              "--web-root", "/usr/share/pealab/web", "--token-file", "/data/token", "--generate-token",
              "--workers", "2"]
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - pealab-data:/data
    stop_signal: SIGTERM     # drains: running runs stop and are stored
    # The drain stores the results of the runs in progress; with big results that takes longer
    # than the runtime's default 10 s (measured: web/docs/results/performance.md "Shutdown drain"), so allow 30 s.
    stop_grace_period: 30s
    restart: unless-stopped

volumes:
  pealab-data:
