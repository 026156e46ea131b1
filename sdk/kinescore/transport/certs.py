"""`kinescore certs DIR`: a test CA, certificates and the Zenoh configs of a secure deployment.

Each client is named by its certificate's common name and given a role: `--game NAME:SENSOR[,SENSOR]`
(starts and stops its own sessions on these sensors, reads their results), `--sensor NAME` (publishes
kinescore/sensor/NAME/skeleton), `--therapist NAME:GAME[,GAME]` (reads the summaries of these games'
sessions), `--admin NAME` (everything under kinescore/). Then `kinescore serve --secure DIR`, and each
client opens Zenoh with DIR/clients/NAME.json5. The CA's key (DIR/ca.key) signs new certificates: keep
it off the service's machine in a real deployment (docs/security.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "certs",
        help="a test CA, certificates and Zenoh configs (mTLS + ACL) for `kinescore serve --secure`",
        description=(__doc__ or "").splitlines()[0],
        epilog="Roles and what each may do: docs/security.md.",
    )
    parser.add_argument("directory", type=Path, metavar="DIR", help="where to write (created; an existing CA is kept)")
    parser.add_argument("--game", action="append", default=[], metavar="NAME:SENSOR[,SENSOR]", help="a game client")
    parser.add_argument("--sensor", action="append", default=[], metavar="NAME", help="a sensor (its id is NAME)")
    parser.add_argument(
        "--therapist", action="append", default=[], metavar="NAME:GAME[,GAME]", help="a therapist's reader"
    )
    parser.add_argument("--admin", action="append", default=[], metavar="NAME", help="an administrator")
    parser.add_argument("--host", default="127.0.0.1", help="the service's address in the clients' configs")
    parser.add_argument("--port", type=int, default=7447, help="the service's TLS port (default %(default)s)")
    parser.add_argument("--days", type=int, default=365, help="validity of the certificates (default %(default)s)")
    parser.set_defaults(func=run)


def _bound(text: str, option: str) -> tuple[str, tuple[str, ...]]:
    from kinescore.cli import CliError

    name, sep, rest = text.partition(":")
    bound = tuple(part.strip() for part in rest.split(",") if part.strip())
    if not sep or not bound:
        raise CliError(f"{option} {text!r}: write NAME:ITEM[,ITEM] (e.g. {option} game-1:kinect-1)")
    return name.strip(), bound


def run(args: argparse.Namespace) -> int:
    from kinescore.cli import CliError
    from kinescore.transport.deployment import Client, Deployment, make_deployment

    try:
        clients = []
        for text in args.game:
            name, sensors = _bound(text, "--game")
            clients.append(Client(name, "game", sensors=sensors))
        clients += [Client(name, "sensor") for name in args.sensor]
        for text in args.therapist:
            name, owners = _bound(text, "--therapist")
            clients.append(Client(name, "therapist", owners=owners))
        clients += [Client(name, "admin") for name in args.admin]
        if not clients:
            raise CliError("name at least one client (--game, --sensor, --therapist or --admin)")
        deployment = Deployment(clients=tuple(clients), host=args.host, port=args.port)
        directory = make_deployment(args.directory, deployment, days=args.days)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    print(f"kinescore certs: {len(clients)} client(s) in {directory}")
    print(f"  service:  kinescore serve --secure {directory}")
    for client in clients:
        print(f"  {client.role:9} {client.name}: zenoh config {directory / 'clients' / (client.name + '.json5')}")
    return 0
