#!/usr/bin/env bash
# Installs what is missing of: the Mesa EGL libraries (headless OpenGL on the CPU: llvmpipe),
# redis-server (the tests of the Celery back-end start a private instance of it),
# Debian's chromium and chromium-driver (the playground's and the glTF tests drive them), node
# and npm; then the pinned npm packages of tools/gltf (the Khronos glTF-Validator, three.js),
# with `npm ci` from its lockfile, when they are missing or older than the lockfile.
set -euo pipefail
missing=()
ldconfig -p | grep -q 'libEGL.so.1 ' || missing+=(libegl1)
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
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing ${missing[*]}" >&2
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
fi
tools="$(dirname "$0")/../tools/gltf"
stamp="$tools/node_modules/.package-lock.json"
if [ ! -f "$stamp" ] || [ "$tools/package-lock.json" -nt "$stamp" ]; then
  echo "installing the npm packages of tools/gltf (npm ci)" >&2
  npm ci --prefix "$tools" --no-audit --no-fund --loglevel=error >/dev/null
fi
