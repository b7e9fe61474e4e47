#!/usr/bin/env bash
# Installs what is missing of: the Mesa EGL libraries (headless OpenGL on the CPU: llvmpipe),
# redis-server (the tests of the Celery back-end start a private instance of it), and
# Debian's chromium and chromium-driver (the playground's browser tests drive them).
set -euo pipefail
missing=()
ldconfig -p | grep -q 'libEGL.so.1 ' || missing+=(libegl1)
ldconfig -p | grep -q 'libEGL_mesa.so.0 ' || missing+=(libegl-mesa0)
ls /usr/lib/*/dri/swrast_dri.so /usr/lib/dri/swrast_dri.so >/dev/null 2>&1 || missing+=(libgl1-mesa-dri)
# the distributed back-end's tests start their own private redis-server
command -v redis-server >/dev/null 2>&1 || missing+=(redis-server)
# the playground's tests drive headless chromium through chromedriver (selenium)
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
command -v chromedriver >/dev/null 2>&1 || missing+=(chromium-driver)
if [ ${#missing[@]} -eq 0 ]; then exit 0; fi
echo "installing ${missing[*]}" >&2
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
  "${missing[@]}" >/dev/null
