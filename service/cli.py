"""``texgen``: the renderer's commands plus ``serve``, ``worker``, ``keys`` and the client's
``submit`` and ``wait``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from texgen_client import cli as client_cli

from renderer import cli as renderer_cli


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from service.app import create_app
    from service.core import logs
    from service.core.settings import Settings

    overrides: dict[str, Any] = {}
    if args.workers is not None:
        overrides["workers"] = args.workers
    if args.data_dir is not None:
        overrides["data_dir"] = Path(args.data_dir)
    if args.broker is not None:
        overrides["broker"] = args.broker
    if args.auth is not None:
        overrides["auth"] = args.auth
    overrides.update(_store_options(args))
    settings = Settings(**overrides, host=args.host)
    logs.setup(args.log_level.upper())
    uvicorn.run(
        create_app(settings),
        host=args.host,
        port=args.port,
        log_config=None,
        access_log=False,
        timeout_graceful_shutdown=int(settings.drain_grace_s) + 5,
    )
    return 0


def cmd_worker(args: argparse.Namespace) -> int:
    from service.backend.distributed.tasks import run_worker
    from service.core import logs
    from service.core.settings import Settings

    overrides: dict[str, Any] = {}
    if args.broker is not None:
        overrides["broker"] = args.broker
    if args.data_dir is not None:
        overrides["data_dir"] = Path(args.data_dir)
    overrides.update(_store_options(args))
    settings = Settings(**overrides)
    if not settings.broker:
        print("error: texgen worker needs --broker redis://… (or TEXGEN_BROKER)", file=sys.stderr)
        return 2
    logs.setup(args.log_level.upper())
    return run_worker(settings, args.concurrency, args.device_index, args.log_level)


def _store_options(args: argparse.Namespace) -> dict[str, Any]:
    """--result-store and --asset-store: a directory or s3://bucket/prefix (DESIGN §20)."""
    out: dict[str, Any] = {}
    if args.result_store is not None:
        out["result_store"] = args.result_store
    if args.asset_store is not None:
        out["asset_store"] = args.asset_store
    return out


def _key_store(args: argparse.Namespace) -> Any:
    """The store ``texgen serve`` with these options uses: Redis with a broker, else the
    SQLite file under the data directory."""
    from service.app import job_store
    from service.core.settings import Settings

    overrides: dict[str, Any] = {}
    if args.data_dir is not None:
        overrides["data_dir"] = Path(args.data_dir)
    if args.broker is not None:
        overrides["broker"] = args.broker
    return job_store(Settings(**overrides))


def _audit(store: Any, tenant: str, action: str, key_id: str, status: int) -> None:
    """The audit record of a key change made here (DESIGN §18): no caller key, no request."""
    import time

    store.audit(
        {"time": time.time(), "tenant": tenant, "key_id": None, "action": action,
         "resource": f"key:{key_id}", "status": status, "request_id": None}
    )  # fmt: skip


def cmd_keys(args: argparse.Namespace) -> int:
    """``texgen keys create | list | revoke``: the same keys as POST/GET/DELETE /v1/keys."""
    import time

    from pydantic import ValidationError

    from schemas.tenants import KeyCreate
    from service.api.auth import new_key
    from service.jobs.presenters import key_created, key_info

    store = _key_store(args)
    try:
        if args.action == "create":
            try:
                body = KeyCreate(
                    tenant=args.tenant, scopes=args.scope, expires_days=args.expires_days
                )
            except ValidationError as exc:
                for e in exc.errors(include_url=False):
                    where = "/".join(str(p) for p in e["loc"])
                    print(f"error: --{where.split('/')[0]}: {e['msg']}", file=sys.stderr)
                return 2
            row, key = new_key(body.tenant, list(body.scopes), body.expires_days)
            store.add_key(row)
            _audit(store, row.tenant, "key.create", row.id, 201)
            print(key_created(row, key).model_dump_json())
        elif args.action == "list":
            for row in store.list_keys(args.tenant):
                print(key_info(row).model_dump_json())
        else:
            revoked = store.revoke_key(args.id, time.time())
            if revoked is None:
                print(f"error: no key {args.id}", file=sys.stderr)
                return 1
            _audit(store, revoked.tenant, "key.revoke", revoked.id, 204)
            print(key_info(store.get_key(args.id)).model_dump_json())
    finally:
        store.close()
    return 0


def parser() -> argparse.ArgumentParser:
    p = renderer_cli.parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    s = _serve_parser(sub)
    _keys_parser(sub)
    w = _worker_parser(sub)
    for each in (s, w):
        each.add_argument(
            "--result-store",
            default=None,
            help="results: a directory or s3://bucket/prefix (TEXGEN_RESULT_STORE); endpoint"
            " TEXGEN_S3_ENDPOINT_URL, credentials the AWS variables",
        )
        each.add_argument(
            "--asset-store", default=None, help="assets: a directory or s3://bucket/prefix"
        )
    # submit and wait are the client library's (clients/python, DESIGN §27)
    client_cli.add_commands(sub, names=("submit", "wait"))
    from service.rendertests.runner import add_parser as add_test_parser

    add_test_parser(sub)  # texgen test DIR (DESIGN §25)
    return p


def _serve_parser(sub: Any) -> argparse.ArgumentParser:
    s: argparse.ArgumentParser = sub.add_parser(
        "serve", help="run the HTTP service with an embedded worker pool"
    )
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--port", type=int, default=8000)
    s.add_argument("--workers", type=int, default=None, help="GL worker processes")
    s.add_argument("--data-dir", default=None, help="job table, results and assets")
    s.add_argument("--log-level", default="info", choices=["debug", "info", "warning", "error"])
    s.add_argument("--broker", default=None, help="redis://…: enqueue to Celery workers instead")
    s.add_argument(
        "--auth",
        choices=["off", "keys"],
        default=None,
        help="API keys (DESIGN §18); default: off on a loopback --host, keys otherwise",
    )
    s.set_defaults(func=cmd_serve)
    return s


def _keys_parser(sub: Any) -> None:
    from schemas.tenants import SCOPES

    k = sub.add_parser("keys", help="create, list or revoke API keys (texgen serve --auth keys)")
    ksub = k.add_subparsers(dest="action", required=True)
    kc = ksub.add_parser("create", help="print one JSON object with the key (shown once)")
    kc.add_argument("--tenant", required=True)
    kc.add_argument(
        "--scope", action="append", required=True, choices=SCOPES, help="repeat for several"
    )
    kc.add_argument("--expires-days", type=float, default=None)
    kl = ksub.add_parser("list", help="one JSON object per key (never a secret)")
    kl.add_argument("--tenant", default=None)
    kr = ksub.add_parser("revoke", help="revoke a key by its id: at once, everywhere")
    kr.add_argument("id")
    for each in (kc, kl, kr):
        each.add_argument("--data-dir", default=None, help="as texgen serve's")
        each.add_argument("--broker", default=None, help="as texgen serve's (redis://…)")
        each.set_defaults(func=cmd_keys)


def _worker_parser(sub: Any) -> argparse.ArgumentParser:
    w: argparse.ArgumentParser = sub.add_parser(
        "worker", help="run a Celery GL worker for texgen serve --broker"
    )
    w.add_argument("--broker", default=None, help="redis://… (or TEXGEN_BROKER)")
    w.add_argument("--concurrency", type=int, default=1, help="prefork children (GL contexts)")
    w.add_argument("--device-index", type=int, default=None, help="EGL device (GPU) index")
    w.add_argument("--data-dir", default=None, help="scratch (and results/assets by default)")
    w.add_argument("--log-level", default="info", choices=["debug", "info", "warning", "error"])
    w.set_defaults(func=cmd_worker)
    return w


def main(argv: list[str] | None = None) -> int:
    return renderer_cli.main(argv, parser)


if __name__ == "__main__":
    sys.exit(main())
