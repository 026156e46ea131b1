"""`kinescore replay`: a recording published as a live sensor, so the serve + game-client flow runs without a camera.

Any recording `kinescore.sensors` reads (JSONL, Kinect v2 text/CSV, UI-PRMD, KERAAL, KIMORE, NTU, a
`kinescore synth` session) goes out frame by frame on `kinescore/sensor/{ID}/skeleton`, paced on the
wall clock at the recording's own rate (or `--rate`), exactly as a sensor bridge publishes a live
Kinect. The frames keep their recorded times; `--loop` replays the recording again and again with the
times carried on, so the service sees one long session in time order, never a frame out of order.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

from kinescore.transport.config import add_zenoh_arguments

DEFAULT_RATE_HZ = 30.0  # the Kinect v2's rate, for recordings that do not say theirs
WAIT_FOR_SUBSCRIBER_S = 10.0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "replay",
        help="publish a recording as a live sensor on Zenoh",
        description=__doc__.splitlines()[0],
        epilog="Example: kinescore serve --listen tcp/127.0.0.1:7447 --sensor kinect-1 --exercise deep_squat, "
        "then kinescore replay squats.jsonl --sensor kinect-1 --connect tcp/127.0.0.1:7447",
    )
    parser.add_argument("recording", type=Path, help="the recording to publish (any format `kinescore convert` reads)")
    parser.add_argument(
        "--sensor", required=True, metavar="ID", help="sensor id: frames go to kinescore/sensor/ID/skeleton"
    )
    parser.add_argument("--format", help="recording format (default: detected from the file)")
    parser.add_argument(
        "--rate", type=float, metavar="HZ", help="frames per second on the wall clock (default: the recording's)"
    )
    parser.add_argument("--loop", action="store_true", help="replay again and again until interrupted")
    parser.add_argument(
        "--wait",
        type=float,
        default=WAIT_FOR_SUBSCRIBER_S,
        metavar="S",
        help=f"wait up to S seconds for a subscriber (the service) before publishing (default {WAIT_FOR_SUBSCRIBER_S:g})",
    )
    add_zenoh_arguments(parser)
    parser.set_defaults(func=run)


def looped(frames: list, period_s: float, loop: bool) -> Iterator:
    """The frames once, or for ever with each pass's times carried on after the last one's."""
    from kinescore.transport.sensor import shifted

    yield from frames
    span = frames[-1].t - frames[0].t + period_s
    offset = span
    while loop:
        yield from shifted(frames, offset)
        offset += span


def run(args: argparse.Namespace) -> int:
    from kinescore.cli import CliError
    from kinescore.sensors import read_recording
    from kinescore.transport.config import config_from_args, open_session
    from kinescore.transport.sensor import publish_frames, sensor_publisher, wait_for_subscriber

    if args.rate is not None and not args.rate > 0:
        raise CliError(f"--rate must be a positive number of frames per second, got {args.rate}")
    if not args.wait >= 0:
        raise CliError(f"--wait must be zero or more seconds, got {args.wait}")
    recording = read_recording(args.recording, args.format)
    if not recording.frames:
        raise CliError(f"{args.recording}: the recording has no frames to replay")
    recorded_rate = recording.rate_hz or DEFAULT_RATE_HZ
    rate_hz = args.rate or recorded_rate
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())

    with open_session(config_from_args(args)) as zsession:
        publisher = sensor_publisher(zsession, args.sensor)
        if not wait_for_subscriber(publisher, args.wait, stop):
            print(
                f"kinescore replay: no subscriber on sensor {args.sensor!r} after {args.wait:g} s; publishing anyway",
                file=sys.stderr,
            )
        print(
            f"replaying {len(recording.frames)} frames of {args.recording} on sensor {args.sensor!r} at {rate_hz:g} Hz"
            + (" (looped; Ctrl-C ends it)" if args.loop else ""),
            file=sys.stderr,
            flush=True,
        )
        sent = publish_frames(publisher, looped(list(recording.frames), 1.0 / recorded_rate, args.loop), rate_hz, stop)
        publisher.undeclare()
    print(f"sent {sent} frames", file=sys.stderr)
    return 0
