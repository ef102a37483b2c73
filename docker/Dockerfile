# pealab on Debian 12, in two stages: `build` has the compilers, the -dev packages and Node (for
# the web vendor step); the runtime stage has the server binary, the built web assets and the
# shared libraries the binary links (found by ldd, mapped to their Debian packages), nothing else.
#   buildah bud -f docker/Dockerfile -t pealab:dev .     (or docker build; see web/docs/guides/deployment.md "Container")
FROM debian:12 AS build
WORKDIR /src
COPY docker/install-deps.sh docker/install-deps.sh
RUN bash docker/install-deps.sh --build && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPEALAB_BUILD_TESTS=OFF \
 && cmake --build build --target pealab web_vendor -j "$(nproc)" \
 && mkdir -p /out/web \
 && cp -a web/index.html web/favicon.svg web/css web/js web/vendor web/docs /out/web/ \
 && install -m 0755 -s build/pealab /out/pealab \
 && ldd build/pealab | awk '$3 ~ /^\// {print $3}' | xargs -r dpkg -S 2>/dev/null \
      | cut -d: -f1 | sort -u > /out/runtime-packages.txt \
 && cat /out/runtime-packages.txt
# The Debian packages of the shared libraries the binary links. With merged /usr, ldd prints
# /lib/... paths that dpkg may know as /usr/lib/... (or the other way round): ask for each
# spelling and the resolved target until one is known. (The list above misses such libraries;
# this one replaces it.)
RUN ldd /out/pealab | awk '$3 ~ /^\// {print $3}' | while read -r lib; do \
      for p in "$lib" "$(readlink -f "$lib")" "/usr$lib" "${lib#/usr}"; do dpkg -S "$p" 2>/dev/null && break; done; \
    done | cut -d: -f1 | sort -u > /out/runtime-packages.txt \
 && cat /out/runtime-packages.txt \
 && test "$(ldd /out/pealab | grep -c '=> /')" -gt 0 && grep -q libsqlite3 /out/runtime-packages.txt

FROM debian:12 AS runtime
COPY --from=build /out/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive xargs -a /tmp/runtime-packages.txt apt-get install -y -qq --no-install-recommends \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/cache/debconf/*-old /var/log/* /usr/share/doc /usr/share/man \
           /usr/share/locale /usr/share/info /tmp/runtime-packages.txt \
 && useradd --system --uid 10001 --user-group --home-dir /data --no-create-home --shell /usr/sbin/nologin pealab \
 && mkdir -p /data && chown pealab:pealab /data && chmod 0700 /data
COPY --from=build /out/pealab /usr/local/bin/pealab
COPY --from=build /out/web /usr/share/pealab/web

# One layer holding the final file system: what the runtime stage deleted (apt lists, docs,
# locales, and whatever the base image carried of them) is not shipped in a lower layer.
FROM scratch
COPY --from=runtime / /
ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
USER pealab
WORKDIR /data
# The database and the token live on the volume.
VOLUME ["/data"]
EXPOSE 8080
# bash's /dev/tcp: no curl in the image. HTTP/1.0 needs no Host header. (buildah keeps a
# HEALTHCHECK only with --format docker.)
HEALTHCHECK --interval=30s --timeout=3s --start-period=10s \
  CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /api/health HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q '\"ok\":true' <&3"]
# Inside a container the server listens beyond loopback, which requires a token: on the first
# start it is generated on the volume (mode 0600) and printed once (`docker logs`).
CMD ["/usr/local/bin/pealab", "serve", "--listen", "0.0.0.0:8080", "--db", "/data/pealab.db", \
     "--web-root", "/usr/share/pealab/web", "--token-file", "/data/token", "--generate-token"]
