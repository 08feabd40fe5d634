"""The ``uav-aco`` console script: ``serve`` (the web app) and the headless commands."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from planner.cli import USER_ERRORS, OneLineParser, add_convert_parser, add_plan_parser


def add_serve_parser(sub: Any) -> None:
    p = sub.add_parser("serve", help="start the web app", description="Start the interactive web app.")
    p.add_argument("map", nargs="?", default=None, help="map file or bundled map name (default: the classic 20x20 map)")
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080)")
    p.set_defaults(func=cmd_serve)


def cmd_serve(args: argparse.Namespace) -> int:
    from app.server import serve  # viser is imported only for this command

    serve(args.map, host=args.host, port=args.port)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="uav-aco", description="UAV path planning with an improved ant colony algorithm.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    add_serve_parser(sub)
    add_plan_parser(sub)
    add_convert_parser(sub)
    try:
        from planner.experiments.cli import add_experiment_parsers
    except ImportError:  # the experiments package is optional during development
        pass
    else:
        add_experiment_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error already printed as one line
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return int(args.func(args))
    except USER_ERRORS as exc:
        print(f"uav-aco {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
