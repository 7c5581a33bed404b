# syntax=docker/dockerfile:1
# vortexd container image (deploy/README.md). Build from the repository root:
#   docker build -f deploy/docker/Dockerfile -t vortexd:0.1.0 .
#   docker run --rm -p 50051:50051 -p 9464:9464 --stop-timeout 45 -v vortexd-data:/var/lib/vortexd vortexd:0.1.0
# --stop-timeout must exceed the drain (drain-timeout = 30 in deploy/docker/vortexd.conf); Docker's
# default of 10 s would SIGKILL calls in flight. The binaries are built for x86-64-v3 (AVX2+FMA;
# pass --build-arg VORTEXD_MARCH=x86-64 for older CPUs). Sessions live in memory only: a new
# container starts with none.

# ---- build: the project's own dependency list and build script --------------------------------
FROM debian:bookworm AS build
ARG VORTEXD_MARCH=x86-64-v3
WORKDIR /src
COPY deploy/install-deps.sh deploy/install-deps.sh
RUN bash deploy/install-deps.sh --build && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake --preset release -G Ninja -DVORTEXD_MARCH="${VORTEXD_MARCH}" -DVORTEXD_BUILD_BENCHMARKS=OFF -DVORTEXD_BUILD_TESTS=OFF \
    && cmake --build --preset release --target vortexd vortexd-health \
    && strip build/release/bin/vortexd build/release/bin/vortexd-health

# ---- runtime: the shared libraries only, an unprivileged user, the data volume -----------------
FROM debian:bookworm AS runtime
RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
       libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 libre2-9 libc-ares2 libssl3 \
       libspdlog1.10 libfmt9 libgomp1 libsqlite3-0 libsleef3 \
    && rm -rf /var/lib/apt/lists/* \
    && groupadd --system --gid 10001 vortexd \
    && useradd --system --uid 10001 --gid 10001 --home-dir /var/lib/vortexd --no-create-home \
       --shell /usr/sbin/nologin vortexd \
    && install -d -o 10001 -g 10001 -m 0750 /var/lib/vortexd
COPY --from=build /src/build/release/bin/vortexd /src/build/release/bin/vortexd-health /usr/local/bin/
COPY deploy/docker/vortexd.conf /etc/vortexd/vortexd.conf
USER 10001:10001
WORKDIR /var/lib/vortexd
VOLUME ["/var/lib/vortexd"]
# gRPC (vortexd.v1.Aerodynamics, grpc.health.v1, reflection) and Prometheus /metrics.
EXPOSE 50051 9464
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=10s --timeout=5s --start-period=15s --retries=3 \
    CMD ["/usr/local/bin/vortexd-health", "127.0.0.1:50051", "--timeout", "3"]
ENTRYPOINT ["/usr/local/bin/vortexd", "--config", "/etc/vortexd/vortexd.conf"]
