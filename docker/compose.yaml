# Texgen distributed (DESIGN §20): Redis (AOF, fsync on every write) as broker and job store,
# SeaweedFS as the S3 store of results and assets, the stateless API, N GL workers (Mesa
# llvmpipe; see Dockerfile.worker-nvidia for GPUs) and Flower to watch the queue. The API and
# the workers share nothing but Redis and the bucket: no volume, each its own scratch
# TEXGEN_DATA_DIR.
#   AWS_SECRET_ACCESS_KEY=… docker-compose -p texgen -f docker/compose.yaml up -d --build
# (-p: Debian's docker-compose, v1, knows no top-level `name`; `docker compose` works too).
# Without Docker Hub: scripts/docker-base.sh, then BASE_IMAGE=texgen-base:bookworm.
#
# The services talk on a network of their own (`texgen`, a bridge), by service name; only the
# API (TEXGEN_PORT, 8000) and Flower (TEXGEN_FLOWER_PORT, 5555) are published, on the host's
# loopback (TEXGEN_PUBLISH: the host address to publish on, 127.0.0.1). The API binds 0.0.0.0
# inside its container, so it requires keys (DESIGN §18): make one with
#   docker-compose -p texgen -f docker/compose.yaml exec api texgen keys create --tenant T \
#     --scope jobs:read --scope jobs:write
# tests/docker runs docker/compose.host.yaml instead: the same services on the host's network,
# bound to 127.0.0.1 (no bridge, no NAT: every packet of the test stays on loopback).
x-texgen-env: &texgen-env
  TEXGEN_BROKER: redis://redis:6379/0
  TEXGEN_RESULT_STORE: s3://texgen/results
  TEXGEN_ASSET_STORE: s3://texgen/assets
  TEXGEN_S3_ENDPOINT_URL: http://s3:8333
  AWS_ACCESS_KEY_ID: ${AWS_ACCESS_KEY_ID:-texgen}
  AWS_SECRET_ACCESS_KEY: ${AWS_SECRET_ACCESS_KEY:?set AWS_SECRET_ACCESS_KEY (the S3 store's secret)}
  AWS_DEFAULT_REGION: us-east-1
  AWS_REGION: us-east-1
  TEXGEN_DATA_DIR: /data
  TEXGEN_TIME_LIMIT_S: "300"
x-build-args: &build-args
  BASE_IMAGE: ${BASE_IMAGE:-python:3.11-slim-bookworm}
  EXTRA_CA_CERT: ${EXTRA_CA_CERT:-}
networks:
  default:
    name: ${TEXGEN_NETWORK:-texgen}
    driver: bridge
services:
  redis:
    image: texgen-redis:${TEXGEN_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile.redis
      network: host
      args: *build-args
    # appendfsync always: a 202 is on disk before it is sent, so no power loss or kernel
    # panic loses a job the API accepted (everysec: up to about a second of them; README,
    # "Reliability", for what it costs a submit)
    command: ["redis-server", "--bind", "0.0.0.0", "--port", "6379", "--protected-mode", "no",
              "--appendonly", "yes", "--appendfsync", "always", "--dir", "/data"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "-p", "6379", "ping"]
      interval: 2s
    restart: unless-stopped
  s3:
    image: texgen-s3:${TEXGEN_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile.s3
      network: host
      args: *build-args
    environment:
      S3_PORT: "8333"
      S3_BIND: 0.0.0.0
      S3_BUCKET: texgen
      AWS_ACCESS_KEY_ID: ${AWS_ACCESS_KEY_ID:-texgen}
      AWS_SECRET_ACCESS_KEY: ${AWS_SECRET_ACCESS_KEY:?set AWS_SECRET_ACCESS_KEY (the S3 store's secret)}
    volumes:
      - s3-data:/data
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8333/healthz')"]
      interval: 2s
    restart: unless-stopped
  api:
    image: texgen-api:${TEXGEN_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile.api
      network: host
      args: *build-args
    command: ["--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *texgen-env
      TEXGEN_PORT: "8000"
    ports:
      - "${TEXGEN_PUBLISH:-127.0.0.1}:${TEXGEN_PORT:-8000}:8000"
    healthcheck:
      test: ["CMD", "python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ['TEXGEN_PORT'])"]
      interval: 5s
    depends_on:
      redis:
        condition: service_healthy
      s3:
        condition: service_healthy
    restart: unless-stopped
  worker:
    image: texgen-worker:${TEXGEN_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile.worker
      network: host
      args: *build-args
    environment: *texgen-env
    depends_on:
      redis:
        condition: service_healthy
      s3:
        condition: service_healthy
    # `texgen worker` restarts its Celery worker when that stops on its own (a broker lost at
    # the wrong moment); the restart policy covers the container's process itself
    restart: unless-stopped
    deploy:
      replicas: 2
  flower:
    image: texgen-api:${TEXGEN_TAG:-latest}
    build:  # the API's image (Flower is installed there): compose builds it once
      context: ..
      dockerfile: docker/Dockerfile.api
      network: host
      args: *build-args
    entrypoint: ["celery", "--broker=redis://redis:6379/0", "flower", "--address=0.0.0.0",
                 "--port=5555"]
    ports:
      - "${TEXGEN_PUBLISH:-127.0.0.1}:${TEXGEN_FLOWER_PORT:-5555}:5555"
    depends_on:
      redis:
        condition: service_healthy
    restart: unless-stopped
volumes:
  redis-data:
  s3-data:
