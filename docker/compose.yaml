# Texgen distributed: Redis (AOF) as broker and job store, the stateless API, N GL workers
# (Mesa llvmpipe; see Dockerfile.worker-nvidia for GPUs), and Flower to watch the queue.
#   docker compose -f docker/compose.yaml up --build --scale worker=4
name: texgen
services:
  redis:
    image: redis:7-alpine
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
  api:
    build:
      context: ..
      dockerfile: docker/Dockerfile.api
    command: ["--broker", "redis://redis:6379/0"]
    environment:
      TEXGEN_DATA_DIR: /data
      TEXGEN_TIME_LIMIT_S: "300"
    ports:
      - "8000:8000"
    volumes:
      - results:/data
    depends_on:
      redis:
        condition: service_healthy
  worker:
    build:
      context: ..
      dockerfile: docker/Dockerfile.worker
    command: ["--broker", "redis://redis:6379/0"]
    environment:
      TEXGEN_DATA_DIR: /data
      TEXGEN_TIME_LIMIT_S: "300"
    volumes:
      - results:/data
    depends_on:
      redis:
        condition: service_healthy
    deploy:
      replicas: 2
  flower:
    image: mher/flower:2.0
    command: ["celery", "--broker=redis://redis:6379/0", "flower", "--port=5555"]
    ports:
      - "5555:5555"
    depends_on:
      - redis
volumes:
  redis-data:
  results:
