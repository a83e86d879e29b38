# docker compose -f docker/compose.yaml up --build
services:
  msm:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "8080:8080"
    volumes:
      - msm-data:/data
    environment:
      RUST_LOG: info
    stop_grace_period: 40s
    restart: unless-stopped
volumes:
  msm-data:
