# pealab on Debian 12: the same package list as the Makefile and CI.
FROM debian:12
WORKDIR /src
COPY docker/install-deps.sh docker/install-deps.sh
RUN bash docker/install-deps.sh
COPY . .
RUN make build
EXPOSE 8080
# The database (and, without compose secrets, the token file) live on a volume.
VOLUME ["/data"]
HEALTHCHECK --interval=30s --timeout=3s CMD curl -fsS http://127.0.0.1:8080/api/health || exit 1
# Inside a container the server must listen beyond loopback, which requires a token file.
CMD ["./build/pealab", "serve", "--listen", "0.0.0.0:8080", "--db", "/data/pealab.db", "--token-file", "/data/token"]
