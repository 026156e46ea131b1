"""`kinescore serve`: the long-running live scoring service on Zenoh (see docs/protocol.md).

Sessions are started by `kinescore/control/start` queries (or one with `--sensor ID --exercise ID`);
SIGINT/SIGTERM finish every session (final summaries published and logged) and close Zenoh.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
from pathlib import Path

from kinescore.transport.config import FRAME_THREADS, add_zenoh_arguments, config_from_args, open_session


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "serve",
        help="run the live scoring service on Zenoh",
        description=__doc__.splitlines()[0],
        epilog="Keys and messages: docs/protocol.md. Finished sessions are appended to --log "
        "(default $XDG_DATA_HOME/kinescore/sessions.jsonl, i.e. ~/.local/share/kinescore/sessions.jsonl).",
    )
    add_zenoh_arguments(parser)
    parser.add_argument("--sensor", metavar="ID", help="start one session on this sensor at start-up (with --exercise)")
    parser.add_argument("--exercise", metavar="ID", help="profile id of the start-up session")
    parser.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE", help="override of the start-up profile"
    )
    parser.add_argument("--session-id", metavar="ID", help="id of the start-up session (default: a fresh uuid)")
    parser.add_argument(
        "--frame-rate", type=float, metavar="HZ", help="frame results per second and session (default: every frame)"
    )
    parser.add_argument("--log", metavar="PATH", type=Path, help="JSONL file finished sessions are appended to")
    parser.add_argument("--no-log", action="store_true", help="do not write the session log")
    parser.add_argument(
        "--threads", type=int, default=FRAME_THREADS, help=f"threads running sessions (default {FRAME_THREADS})"
    )
    parser.set_defaults(func=run)


# A thread waiting for the GIL (a control query, the summary queryable on Zenoh's threads, the frame
# thread after a put) should get it soon, not up to 5 ms (CPython's default switch interval) later.
SWITCH_INTERVAL_S = 0.0005


def run(args: argparse.Namespace) -> int:
    from threadpoolctl import threadpool_limits

    from kinescore import messages as msg
    from kinescore.cli import CliError
    from kinescore.exercise.overrides import parse_assignments
    from kinescore.transport.service import Service, default_log_path

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s", stream=sys.stderr)
    if (args.sensor is None) != (args.exercise is None):
        raise CliError("--sensor and --exercise go together (one session at start-up)")
    if args.frame_rate is not None and args.frame_rate <= 0:
        raise CliError(f"--frame-rate must be positive (Hz), got {args.frame_rate}")
    overrides = parse_assignments(args.set)  # a ProfileError (ValueError) names a bad --set
    log_path = None if args.no_log else (args.log or default_log_path())
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())

    # Sessions run one after the other on the frame thread: BLAS threads of their own would only fight over the cores.
    threadpool_limits(1)
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    config = config_from_args(args)
    zsession = open_session(config)
    service = Service(zsession, frame_rate_hz=args.frame_rate, log_path=log_path, frame_threads=args.threads)
    try:
        if args.sensor is not None:
            request = {"sensor_id": args.sensor, "exercise": args.exercise, "session_id": args.session_id}
            try:
                reply = service.start_session(msg.StartRequest(**request, overrides=overrides))
            except msg.ControlError as exc:
                raise CliError(exc.message.error) from None
            print(f"session {reply.session_id} started: {reply.exercise} on sensor {reply.sensor_id}", flush=True)
        endpoints = ", ".join(args.listen + args.connect) or "scouting"
        mode = json.loads(config.get_json("mode")) or "peer"  # unset means Zenoh's default
        print(f"kinescore serve: ready ({mode}, {endpoints}); log: {log_path or 'none'}", flush=True)
        while not stop.wait(0.1):
            pass
    finally:
        summaries = service.close()
        zsession.close()
    print(f"kinescore serve: stopped; {len(summaries)} session(s) finished at shutdown", flush=True)
    return 0
