# Multi-stage build of the msm service. Not built in CI (no Docker engine there).
#   docker build -f docker/Dockerfile -t msm .
#   docker run --stop-timeout 60 -p 127.0.0.1:8080:8080 -v msm-data:/data msm
# `--stop-timeout 60` (compose: stop_grace_period) gives running jobs their
# grace (`--grace-seconds`, 30 here) plus the time to requeue them and drain
# connections (about 15 s) before the engine sends SIGKILL; Docker's default
# of 10 s would kill every job that needs longer than that to finish.
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src ./src
COPY api ./api
COPY benches ./benches
COPY tests ./tests
RUN cargo build --release --bin msm

FROM debian:bookworm-slim
# curl for the health check (the image's /bin/sh is dash, which has no /dev/tcp)
RUN apt-get update \
    && apt-get install -y --no-install-recommends curl \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --home-dir /data msm \
    && mkdir -p /data && chown msm /data
COPY --from=build /src/target/release/msm /usr/local/bin/msm
COPY api /usr/share/msm/api
USER msm
VOLUME ["/data"]
EXPOSE 8080
# /health needs no token; -f makes any status >= 400 a failure
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
    CMD ["curl", "--fail", "--silent", "--show-error", "--max-time", "3", "http://127.0.0.1:8080/health"]
STOPSIGNAL SIGTERM
# Inside the container the server listens on all interfaces; publish the port on
# 127.0.0.1 (as compose.yaml does) unless a token is set (MSM_TOKEN).
ENTRYPOINT ["msm", "serve", "--host", "0.0.0.0", "--port", "8080", "--data", "/data"]
CMD ["--grace-seconds", "30"]
