#!/usr/bin/env bash
# Builds the local base image texgen-base:bookworm from Debian's packages alone (debootstrap,
# no Docker Hub): bookworm minbase with python3 (3.11), python3-venv, python3-pip and
# ca-certificates. The Dockerfiles take it as `--build-arg BASE_IMAGE=texgen-base:bookworm` and
# create their venv at /opt/venv exactly as on the official python:3.11-slim-bookworm.
# Idempotent: nothing to do when the image exists; the root file system is cached as a tarball
# under ~/.cache/texgen-docker, so building the image again (after `docker rmi`, or on a
# daemon with an empty store) only imports it.
#   scripts/docker-base.sh [IMAGE]        (default: texgen-base:bookworm; MIRROR= to override)
set -euo pipefail
image="${1:-texgen-base:bookworm}"
suite=bookworm
mirror="${MIRROR:-http://deb.debian.org/debian}"
packages="python3,python3-venv,python3-pip,python-is-python3,ca-certificates"
if docker image inspect "$image" >/dev/null 2>&1; then
  exit 0
fi
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
cache="${XDG_CACHE_HOME:-$HOME/.cache}/texgen-docker"
mkdir -p "$cache"
# the tarball's name says what is in it: another package list or mirror is another tarball
key="$(printf '%s %s %s 1' "$suite" "$mirror" "$packages" | sha256sum | cut -c1-12)"
rootfs_tar="$cache/rootfs-$suite-$key.tar"
if [ ! -f "$rootfs_tar" ]; then
  work="$(mktemp -d)"
  trap '$sudo rm -rf "$work"' EXIT
  echo "debootstrap $suite (minbase + $packages) from $mirror" >&2
  $sudo debootstrap --variant=minbase --include="$packages" "$suite" "$work/rootfs" "$mirror" \
    >"$work/debootstrap.log" 2>&1 || { tail -30 "$work/debootstrap.log" >&2; exit 1; }
  # the official image's sources (updates and security), then its security fixes
  $sudo tee "$work/rootfs/etc/apt/sources.list" >/dev/null <<EOF
deb $mirror $suite main
deb $mirror $suite-updates main
deb ${mirror%/debian}/debian-security $suite-security main
EOF
  $sudo cp /etc/resolv.conf "$work/rootfs/etc/resolv.conf"
  $sudo chroot "$work/rootfs" sh -c 'apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
    apt-get upgrade -y -qq && apt-get clean' >>"$work/debootstrap.log" 2>&1 \
    || { tail -30 "$work/debootstrap.log" >&2; exit 1; }
  # as slim images do: no package lists or caches; Docker provides resolv.conf and hostname
  $sudo sh -c "rm -rf '$work/rootfs'/var/lib/apt/lists/* '$work/rootfs'/var/cache/apt/*.bin \
    '$work/rootfs'/var/log/*.log '$work/rootfs'/tmp/* && : > '$work/rootfs/etc/resolv.conf'"
  $sudo tar -C "$work/rootfs" --numeric-owner -cf "$rootfs_tar.part" .
  $sudo mv "$rootfs_tar.part" "$rootfs_tar"
fi
docker import \
  --change 'ENV LANG=C.UTF-8' \
  --change 'CMD ["python3"]' \
  --message "debootstrap $suite minbase + $packages" \
  "$rootfs_tar" "$image" >/dev/null
echo "built $image" >&2
