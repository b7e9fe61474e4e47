#!/bin/sh
# Run in every Texgen image right after FROM, the same on the official python image and on
# scripts/docker-base.sh's: the venv /opt/venv (the Dockerfile's ENV puts it on PATH; bookworm's
# own pip refuses installs into the system, PEP 668), the user texgen (uid 10001) with its
# scratch directory /data, and the extra CAs of EXTRA_CA_CERT (a build argument: PEM text, one
# or more certificates) when given: into the system's trust store, one file per certificate,
# and that store named to pip in /etc/pip.conf (what PIP_CERT says).
#   texgen-image-setup [PYTHON]        (default python3)
set -eu
python="${1:-python3}"
if [ -n "${EXTRA_CA_CERT:-}" ]; then
  printf '%s\n' "$EXTRA_CA_CERT" | awk '/-BEGIN CERTIFICATE-/ { n++ }
    n { print > ("/usr/local/share/ca-certificates/texgen-extra-" n ".crt") }'
  update-ca-certificates >/dev/null
  printf '[global]\ncert = /etc/ssl/certs/ca-certificates.crt\n' >/etc/pip.conf
fi
"$python" -m venv /opt/venv
useradd --system --uid 10001 --home-dir /data texgen
mkdir -p /data
chown texgen /data
