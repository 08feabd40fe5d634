"""The ``uav-aco`` console script: ``serve`` (the web app) and the headless commands."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from app.cli.common import USER_ERRORS, CLIError, OneLineParser, host_type, port_type
from app.cli.generate import add_generate_parser
from app.cli.plan import add_convert_parser, add_plan_parser
from app.cli.replay import add_replay_parsers
from app.cli.swarm import add_swarm_parser

__all__ = ["PORT_TRIES", "build_parser", "check_can_listen", "host_type", "main", "port_type"]

PORT_TRIES = 1000
"""How many ports from ``--port`` up viser tries when one is taken (its own loop; mirrored by the pre-flight check)."""


def check_can_listen(host: str, port: int) -> None:
    """Bind (and release) ``host:port`` the way the server will, so a bad address fails here, in one line.

    viser's ``ViserServer`` starts its socket in a background thread and waits
    for it without a timeout: if the bind fails for any reason but a taken
    port, the thread gives up (or retries 1000 ports) and the main thread
    waits forever. A taken port is fine: like viser, the next free one up is
    used.

    Raises:
        CLIError: naming ``--host`` or ``--port``.
    """
    import errno
    import os
    import socket

    flags = socket.AI_PASSIVE | (0 if host == "localhost" else socket.AI_NUMERICHOST)
    attempts = range(port, min(port + PORT_TRIES, 65536)) if port else range(0, 1)
    for attempt in attempts:
        try:
            infos = socket.getaddrinfo(host, attempt, type=socket.SOCK_STREAM, flags=flags)
        except OSError as exc:  # socket.gaierror
            raise CLIError(f"--host {host}: cannot be used ({exc.strerror or exc})") from None
        socks: list[socket.socket] = []
        try:
            for family, kind, proto, _, address in infos:
                sock = socket.socket(family, kind, proto)
                socks.append(sock)
                if os.name == "posix":  # what asyncio's create_server does
                    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                if family == socket.AF_INET6 and hasattr(socket, "IPPROTO_IPV6"):
                    sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
                sock.bind(address)
            return
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                continue
            if exc.errno == errno.EACCES:
                raise CLIError(
                    f"--port {attempt}: permission denied (ports below 1024 need administrator rights)"
                ) from None
            if exc.errno == errno.EADDRNOTAVAIL:
                raise CLIError(f"--host {host}: not an address of this machine ({exc.strerror})") from None
            raise CLIError(f"--host {host} --port {attempt}: cannot listen there ({exc.strerror or exc})") from None
        finally:
            for sock in socks:
                sock.close()
    if len(attempts) == 1:
        raise CLIError(f"--port {port}: the port is taken")
    raise CLIError(f"--port {port}: it and the next {len(attempts) - 1} ports (up to {attempts[-1]}) are all taken")


def add_serve_parser(sub: Any) -> None:
    p = sub.add_parser("serve", help="start the web app", description="Start the interactive web app.")
    p.add_argument("map", nargs="?", default=None, help="map file or bundled map name (default: the classic 20x20 map)")
    p.add_argument(
        "--host",
        type=host_type,
        default="127.0.0.1",
        help="IP address to bind, or localhost (default 127.0.0.1: this machine only; 0.0.0.0: every interface)",
    )
    p.add_argument("--port", type=port_type, default=8080, help="port, 0..65535 (default 8080; 0: any free port)")
    p.add_argument(
        "--sessions",
        choices=("private", "shared"),
        default="private",
        help="private (default): every browser its own sandbox; shared: one map and run for all",
    )
    p.add_argument(
        "--presenter-port",
        type=port_type,
        default=None,
        help="the presenter's port (default: --port + 1; 0: any free port)",
    )
    p.add_argument(
        "--presenter-host",
        type=host_type,
        default="127.0.0.1",
        help="where the presenter's port listens (default 127.0.0.1: only this machine can present; "
        "0.0.0.0 only inside a container whose port is published on the host's 127.0.0.1)",
    )
    p.set_defaults(func=cmd_serve)


def cmd_serve(args: argparse.Namespace) -> int:
    check_can_listen(args.host, args.port)  # before any server thread starts: viser would hang on a bad address
    presenter = args.presenter_port if args.presenter_port is not None else (args.port + 1 if args.port else 0)
    check_can_listen(args.presenter_host, min(presenter, 65535))
    from app.web.server import serve  # viser is imported only for this command

    serve(
        args.map,
        host=args.host,
        port=args.port,
        sessions=args.sessions,
        presenter_port=min(presenter, 65535),
        presenter_host=args.presenter_host,
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="uav-aco", description="UAV path planning with an improved ant colony algorithm.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    add_serve_parser(sub)
    add_plan_parser(sub)
    add_convert_parser(sub)
    add_generate_parser(sub)
    add_replay_parsers(sub)
    add_swarm_parser(sub)
    try:
        from app.cli.experiments import add_experiment_parsers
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
