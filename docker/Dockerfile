# Multi-stage build of the msm service. Not built in CI (no Docker engine there).
#   docker build -f docker/Dockerfile -t msm .
#   docker run -p 8080:8080 -v msm-data:/data msm
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src ./src
COPY api ./api
COPY benches ./benches
COPY tests ./tests
RUN cargo build --release --bin msm

FROM debian:bookworm-slim
RUN useradd --system --uid 10001 --home-dir /data msm \
    && mkdir -p /data && chown msm /data
COPY --from=build /src/target/release/msm /usr/local/bin/msm
COPY api /usr/share/msm/api
USER msm
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=3s CMD ["/bin/sh", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080"]
ENTRYPOINT ["msm", "serve", "--host", "0.0.0.0", "--port", "8080", "--data", "/data"]
