# docker compose -f docker/compose.yaml up --build
#
# Two msm instances sharing one PostgreSQL queue, behind one address (nginx on
# 127.0.0.1:8080). Any instance takes any job, and any instance streams any
# job's events. Job artifacts go to one volume both instances mount. To reach
# the API from other machines, set a token (MSM_TOKEN=... in the environment or
# an .env file) and change the proxy's port binding to "8080:8080".
# More instances: `docker compose -f docker/compose.yaml up --scale msm=4`.
#
# One instance on its embedded SQLite store needs none of this:
#   docker build -f docker/Dockerfile -t msm . && \
#   docker run --stop-timeout 60 -p 127.0.0.1:8080:8080 -v msm-data:/data msm
services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: msm
      POSTGRES_PASSWORD: ${MSM_DB_PASSWORD:-msm}
      POSTGRES_DB: msm
    volumes:
      - msm-db:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "msm", "-d", "msm"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped
  msm:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    # the instances migrate the schema at start (under a lock: safe together)
    command: ["--grace-seconds", "30", "--artifacts-dir", "/artifacts", "--lease-seconds", "30"]
    deploy:
      replicas: 2
    depends_on:
      postgres:
        condition: service_healthy
    volumes:
      - msm-artifacts:/artifacts
    environment:
      RUST_LOG: info
      MSM_STORE: postgres://msm:${MSM_DB_PASSWORD:-msm}@postgres:5432/msm
      # empty: no token (fine while the proxy is bound to 127.0.0.1)
      MSM_TOKEN: ${MSM_TOKEN:-}
    # longer than --grace-seconds (30) plus the requeue and drain (about 15 s):
    # SIGKILL only comes after the server has put unfinished jobs back
    stop_grace_period: 60s
    restart: unless-stopped
  proxy:
    image: nginx:1.27-alpine
    depends_on:
      - msm
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    restart: unless-stopped
volumes:
  msm-db:
  msm-artifacts:
