# docker/compose.yaml on the host's network, everything bound to 127.0.0.1 on the ports the
# environment names (TEXGEN_REDIS_PORT, TEXGEN_S3_PORT and the nine after it, TEXGEN_PORT,
# TEXGEN_FLOWER_PORT): what tests/docker runs, so that no packet leaves loopback (no bridge,
# no NAT). The API binds loopback, so keys are off by default, as for `make run`.
#   docker-compose -p texgen -f docker/compose.yaml -f docker/compose.host.yaml up -d
# Host networking gives every container the host's name, and each entry point is pid 1: the
# workers' names (texgen-HOST-PID) would collide but for the host's pid namespace.
# (Published ports mean nothing on the host's network: Docker discards them.)
x-texgen-env: &texgen-env
  TEXGEN_BROKER: redis://127.0.0.1:${TEXGEN_REDIS_PORT:-6379}/0
  TEXGEN_S3_ENDPOINT_URL: http://127.0.0.1:${TEXGEN_S3_PORT:-8333}
services:
  redis:
    network_mode: host
    command: ["redis-server", "--bind", "127.0.0.1", "--port", "${TEXGEN_REDIS_PORT:-6379}",
              "--appendonly", "yes", "--appendfsync", "always", "--dir", "/data"]
    healthcheck:
      test: ["CMD", "redis-cli", "-p", "${TEXGEN_REDIS_PORT:-6379}", "ping"]
  s3:
    network_mode: host
    environment:
      S3_PORT: ${TEXGEN_S3_PORT:-8333}
      S3_BIND: 127.0.0.1
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:${TEXGEN_S3_PORT:-8333}/healthz')"]
  api:
    network_mode: host
    command: ["--host", "127.0.0.1", "--port", "${TEXGEN_PORT:-8000}"]
    environment:
      <<: *texgen-env
      TEXGEN_PORT: ${TEXGEN_PORT:-8000}
  worker:
    network_mode: host
    pid: host
    environment: *texgen-env
  flower:
    network_mode: host
    entrypoint: ["celery", "--broker=redis://127.0.0.1:${TEXGEN_REDIS_PORT:-6379}/0", "flower",
                 "--address=127.0.0.1", "--port=${TEXGEN_FLOWER_PORT:-5555}"]
