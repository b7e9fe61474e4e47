# docker/compose.yaml on the host's network, every service bound to 127.0.0.1 on the ports the
# environment names (TEXGEN_PORT, TEXGEN_REDIS_PORT, TEXGEN_FLOWER_PORT, TEXGEN_S3_PORT — and
# SeaweedFS's eight ports after it and TEXGEN_S3_PORT + 10008): what tests/docker runs, so no
# packet of a test leaves loopback (no bridge, no NAT). A file of its own, not an override of
# compose.yaml: Docker refuses published ports on the host's network, and compose cannot take
# compose.yaml's `ports` away. Keep the two alike (tests/docker/test_stack.py compares them).
#   AWS_SECRET_ACCESS_KEY=… docker-compose -p texgen -f docker/compose.host.yaml up -d --build
# The API binds loopback, so keys are off by default, as for `make run`.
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
    restart: unless-stopped
    command: ["redis-server", "--bind", "127.0.0.1", "--port", "${TEXGEN_REDIS_PORT:-6379}",
              "--appendonly", "yes", "--appendfsync", "always", "--dir", "/data"]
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
    restart: unless-stopped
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
    restart: unless-stopped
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
    restart: unless-stopped
    # host networking gives every container the host's name, and each entry point is pid 1:
    # the workers' names (texgen-HOST-PID) would collide but for the host's pid namespace.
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
    restart: unless-stopped
    entrypoint: ["celery", "--broker=redis://127.0.0.1:${TEXGEN_REDIS_PORT:-6379}/0", "flower",
                 "--address=127.0.0.1", "--port=${TEXGEN_FLOWER_PORT:-5555}"]
    depends_on:
      redis:
        condition: service_healthy
volumes:
  redis-data:
  s3-data:
