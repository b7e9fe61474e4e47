#!/usr/bin/env bash
# Installs what is missing of: the Mesa EGL libraries (headless OpenGL on the CPU: llvmpipe),
# redis-server (the tests of the Celery back-end start a private instance of it),
# Debian's chromium and chromium-driver (the playground's and the glTF tests drive them), node
# and npm; then the pinned npm packages of tools/gltf (the Khronos glTF-Validator, three.js),
# with `npm ci` from its lockfile, when they are missing or older than the lockfile; Docker
# (docker.io, debootstrap and docker-compose) for tests/docker, and a Docker daemon started in
# the background when none answers.
set -euo pipefail
missing=()
ldconfig -p | grep -q 'libEGL.so.1 ' || missing+=(libegl1)
# glcontext looks up libGL.so.1 too (glvnd's, beside libEGL)
ldconfig -p | grep -q 'libGL.so.1 ' || missing+=(libgl1)
ldconfig -p | grep -q 'libEGL_mesa.so.0 ' || missing+=(libegl-mesa0)
compgen -G "/usr/lib/*/dri/swrast_dri.so" >/dev/null || compgen -G /usr/lib/dri/swrast_dri.so >/dev/null || missing+=(libgl1-mesa-dri)
# the distributed back-end's tests start their own private redis-server
command -v redis-server >/dev/null 2>&1 || missing+=(redis-server)
# the playground's tests drive headless chromium through chromedriver (selenium)
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
command -v chromedriver >/dev/null 2>&1 || missing+=(chromium-driver)
# the glTF tests run the validator in node and serve three.js from tools/gltf/node_modules
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)
# tests/docker builds the images on a base made from Debian's packages (scripts/docker-base.sh)
# and runs docker/compose.yaml with Debian's docker-compose (bookworm has no compose plugin)
command -v dockerd >/dev/null 2>&1 || missing+=(docker.io)
command -v debootstrap >/dev/null 2>&1 || [ -x /usr/sbin/debootstrap ] || missing+=(debootstrap)
command -v docker-compose >/dev/null 2>&1 || missing+=(docker-compose)
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing ${missing[*]}" >&2
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
fi
# a Docker daemon: systemd's where it runs, else dockerd in the background (a container, CI)
if ! $sudo docker info >/dev/null 2>&1; then
  echo "starting dockerd" >&2
  if [ -d /run/systemd/system ]; then
    $sudo systemctl start docker
  else
    $sudo sh -c 'nohup dockerd >/var/log/dockerd.log 2>&1 &'
  fi
  for _ in $(seq 60); do $sudo docker info >/dev/null 2>&1 && break; sleep 0.5; done
fi
tools="$(dirname "$0")/../tools/gltf"
stamp="$tools/node_modules/.package-lock.json"
if [ ! -f "$stamp" ] || [ "$tools/package-lock.json" -nt "$stamp" ]; then
  echo "installing the npm packages of tools/gltf (npm ci)" >&2
  npm ci --prefix "$tools" --no-audit --no-fund --loglevel=error >/dev/null
fi
