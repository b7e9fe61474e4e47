#!/bin/sh
# SeaweedFS for Texgen: `weed mini` with its data under /data, the S3 gateway on S3_PORT
# (8333) and SeaweedFS's own servers on the eight ports after it and on S3_PORT + 10008 (the
# admin server's gRPC: weed's plugin worker dials admin.port + 10000, whatever
# -admin.port.grpc says), all bound to S3_BIND (127.0.0.1; 0.0.0.0 on a bridge network), one
# identity (AWS_ACCESS_KEY_ID / AWS_SECRET_ACCESS_KEY), the bucket S3_BUCKET (texgen) made at
# start; no telemetry, no admin UI, WebDAV, Iceberg or Lance.
set -eu
p="${S3_PORT:-8333}"
: "${AWS_ACCESS_KEY_ID:?}" "${AWS_SECRET_ACCESS_KEY:?}"
umask 077
python -c 'import json, os; print(json.dumps({"identities": [{"name": "texgen", "credentials": [{"accessKey": os.environ["AWS_ACCESS_KEY_ID"], "secretKey": os.environ["AWS_SECRET_ACCESS_KEY"]}], "actions": ["Admin", "Read", "Write", "List", "Tagging"]}]}))' >/tmp/identities.json
exec weed mini -dir=/data -ip=127.0.0.1 -ip.bind="${S3_BIND:-127.0.0.1}" \
  -s3.port="$p" -s3.port.grpc=$((p + 1)) \
  -master.port=$((p + 2)) -master.port.grpc=$((p + 3)) \
  -volume.port=$((p + 4)) -volume.port.grpc=$((p + 5)) \
  -filer.port=$((p + 6)) -filer.port.grpc=$((p + 7)) \
  -admin.port=$((p + 8)) \
  -s3.port.iceberg=0 -s3.port.lance=0 -admin.ui=false -webdav=false -master.telemetry=false \
  -s3.config=/tmp/identities.json -bucket="${S3_BUCKET:-texgen}" "$@"
