# docker compose -f docker/compose.yaml up --build
# The API is published on 127.0.0.1 only. To reach it from other machines, set a
# token (MSM_TOKEN=... in the environment or an .env file) and change the port
# binding to "8080:8080".
services:
  msm:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["--grace-seconds", "30"]
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - msm-data:/data
    environment:
      RUST_LOG: info
      # empty: no token (fine while the port is bound to 127.0.0.1)
      MSM_TOKEN: ${MSM_TOKEN:-}
    # longer than --grace-seconds (30) plus the requeue and drain (about 15 s):
    # SIGKILL only comes after the server has put unfinished jobs back
    stop_grace_period: 60s
    restart: unless-stopped
volumes:
  msm-data:
