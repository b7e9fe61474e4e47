# Texgen distributed (DESIGN §20): Redis (AOF) as broker and job store, SeaweedFS as the S3
# store of results and assets, the stateless API, N GL workers (Mesa llvmpipe; see
# Dockerfile.worker-nvidia for GPUs) and Flower to watch the queue. The API and the workers
# share nothing but Redis and the bucket: no volume, each its own scratch TEXGEN_DATA_DIR.
#   AWS_SECRET_ACCESS_KEY=… docker-compose -p texgen -f docker/compose.yaml up -d --build
# (-p: Debian's docker-compose, v1, knows no top-level `name`; `docker compose` works too).
# Without Docker Hub: scripts/docker-base.sh, then BASE_IMAGE=texgen-base:bookworm.
# Every service uses the host's network and binds 127.0.0.1 (the ports below, from the
# environment), so nothing leaves loopback; on a real deployment switch to a bridge network:
# drop network_mode (and the workers' pid), bind 0.0.0.0 (TEXGEN_HOST, S3_BIND, redis --bind),
# name the services instead of 127.0.0.1 (redis://redis:6379/0, http://s3:8333) and publish
# the API's port; an API that binds a public address requires keys (DESIGN §18).
# SeaweedFS takes TEXGEN_S3_PORT, the eight ports after it and TEXGEN_S3_PORT + 10008.
x-texgen-env: &texgen-env
  TEXGEN_BROKER: redis://127.0.0.1:${TEXGEN_REDIS_PORT:-6379}/0
  TEXGEN_RESULT_STORE: s3://texgen/results
  TEXGEN_ASSET_STORE: s3://texgen/assets
  TEXGEN_S3_ENDPOINT_URL: http://127.0.0.1:${TEXGEN_S3_PORT:-8333}
  AWS_ACCESS_KEY_ID: ${AWS_ACCESS_KEY_ID:-texgen}
  AWS_SECRET_ACCESS_KEY: ${AWS_SECRET_ACCESS_KEY:?set AWS_SECRET_ACCESS_KEY (the S3 store's secret)}
  AWS_DEFAULT_REGION: us-east-1
  AWS_REGION: us-east-1
  TEXGEN_DATA_DIR: /data
  TEXGEN_TIME_LIMIT_S: "300"
x-build-args: &build-args
  BASE_IMAGE: ${BASE_IMAGE:-python:3.11-slim-bookworm}
  EXTRA_CA_CERT: ${EXTRA_CA_CERT:-}
services:
  redis:
    image: texgen-redis:${TEXGEN_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile.redis
      network: host
      args: *build-args
    network_mode: host
    command: ["redis-server", "--bind", "127.0.0.1", "--port", "${TEXGEN_REDIS_PORT:-6379}",
              "--appendonly", "yes", "--appendfsync", "everysec", "--dir", "/data"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "-p", "${TEXGEN_REDIS_PORT:-6379}", "ping"]
      interval: 2s
  s3:
    image: texgen-s3:${TEXGEN_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile.s3
      network: host
      args: *build-args
    network_mode: host
    environment:
      S3_PORT: ${TEXGEN_S3_PORT:-8333}
      S3_BUCKET: texgen
      AWS_ACCESS_KEY_ID: ${AWS_ACCESS_KEY_ID:-texgen}
      AWS_SECRET_ACCESS_KEY: ${AWS_SECRET_ACCESS_KEY:?set AWS_SECRET_ACCESS_KEY (the S3 store's secret)}
    volumes:
      - s3-data:/data
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:${TEXGEN_S3_PORT:-8333}/healthz')"]
      interval: 2s
  api:
    image: texgen-api:${TEXGEN_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile.api
      network: host
      args: *build-args
    network_mode: host
    command: ["--host", "${TEXGEN_HOST:-127.0.0.1}", "--port", "${TEXGEN_PORT:-8000}"]
    environment:
      <<: *texgen-env
      TEXGEN_PORT: ${TEXGEN_PORT:-8000}
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:${TEXGEN_PORT:-8000}/healthz')"]
      interval: 5s
    depends_on:
      redis:
        condition: service_healthy
      s3:
        condition: service_healthy
  worker:
    image: texgen-worker:${TEXGEN_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile.worker
      network: host
      args: *build-args
    network_mode: host
    # host networking gives every container the host's name, and each entry point is pid 1:
    # the workers' names (texgen-HOST-PID) would collide but for the host's pid namespace.
    # Drop it with a bridge network.
    pid: host
    environment: *texgen-env
    depends_on:
      redis:
        condition: service_healthy
      s3:
        condition: service_healthy
    deploy:
      replicas: 2
  flower:
    image: texgen-api:${TEXGEN_TAG:-latest}
    build:  # the API's image (Flower is installed there): compose builds it once
      context: ..
      dockerfile: docker/Dockerfile.api
      network: host
      args: *build-args
    network_mode: host
    entrypoint: ["celery", "--broker=redis://127.0.0.1:${TEXGEN_REDIS_PORT:-6379}/0", "flower",
                 "--address=127.0.0.1", "--port=${TEXGEN_FLOWER_PORT:-5555}"]
    depends_on:
      redis:
        condition: service_healthy
volumes:
  redis-data:
  s3-data:
