"""`kinescore demo`: a scripted sensor, the service and a terminal game client, talking Zenoh on loopback.

Everything runs in this one process, on three Zenoh sessions in peer mode (no router, no scouting):
the service listens on a free loopback port; the sensor (a scripted session from kinescore.synth,
published at 30 Hz) and the game client connect to it. The client starts a session with a control
query, then draws a bar per repetition toward the target ROM as the repetitions come in, and the demo
ends by itself when the set is done. `--offline` runs the interim scripted demo
(kinescore.synth.demo: one-frame fits, no Zenoh).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from typing import Any, TextIO

import zenoh

from kinescore.transport import keys
from kinescore.transport.config import free_port, open_session, zenoh_config

SENSOR_ID = "demo-kinect"
SENSOR_RATE_HZ = 30.0  # what scripted sessions are sampled at, like a Kinect v2
BAR_WIDTH = 30
BAR_SPAN = 1.25  # a bar reaches 125 % of the target, so that going beyond it shows


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="live demo: scripted sensor -> service -> terminal game client over Zenoh",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument("--exercise", default="deep_squat", help="profile id (default deep_squat)")
    parser.add_argument("--reps", type=int, default=5, help="repetitions in the set (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scripted session")
    parser.add_argument("--speed", type=float, default=1.0, help="replay speed; 1 = real time (30 Hz)")
    parser.add_argument(
        "--offline",
        action="store_true",
        help="no Zenoh: the scripted session fitted frame by frame, true vs fitted angles",
    )
    parser.set_defaults(func=run)


def bar(fraction: float, width: int = BAR_WIDTH, span: float = BAR_SPAN) -> str:
    """A text bar of `fraction` of the target, drawn up to `span` × target; `│` marks the target."""
    filled = round(max(0.0, min(1.0, fraction / span)) * width)
    target = round(width / span)
    cells = "█" * filled + "░" * (width - filled)
    return cells[:target] + "│" + cells[target:]


class TerminalClient:
    """The demo's game client: subscribes to the session's reps, status and summary and draws them."""

    def __init__(self, zsession: zenoh.Session, out: TextIO) -> None:
        self.zsession = zsession
        self.out = out
        self.target_rom: dict[str, float] = {}
        self.summary: dict[str, Any] | None = None
        self.finished = threading.Event()
        self._lock = threading.Lock()
        self._subscribers: list[zenoh.Subscriber] = []
        self.session_id = ""
        self.live = out.isatty()  # a terminal also gets a live line: the current angle against the target
        self._progress = ""
        self.drawn: set[int] = set()  # indices of the repetitions shown

    def follow(self, session_id: str, target_rom: dict[str, float]) -> None:
        self.session_id, self.target_rom = session_id, target_rom
        callbacks = [(keys.SESSION_REP, self._on_rep), (keys.SESSION_STATUS, self._on_status)]
        callbacks.append((keys.SESSION_SUMMARY, self._on_summary))
        if self.live:
            callbacks.append((keys.SESSION_FRAME, self._on_frame))
        for template, callback in callbacks:
            self._subscribers.append(self.zsession.declare_subscriber(keys.session_key(template, session_id), callback))

    def _print(self, text: str) -> None:
        with self._lock:
            if self.live:
                self.out.write("\r\x1b[2K")  # clear the live line, print, let the next frame redraw it
            print(text, file=self.out, flush=True)

    def _on_frame(self, sample: zenoh.Sample) -> None:
        frame = json.loads(sample.payload.to_bytes())
        joint = next(iter(self.target_rom), None)
        angle = frame["angles_deg"].get(joint) if joint else None
        if joint is None or angle is None:
            return
        line = f"\r\x1b[2K  {'now':<12} {bar(angle / self.target_rom[joint])} {joint} {angle:5.1f}°  {self._progress}"
        with self._lock:
            self.out.write(line)
            self.out.flush()

    def _on_rep(self, sample: zenoh.Sample) -> None:
        rep = json.loads(sample.payload.to_bytes())
        self.drawn.add(rep["index"])
        # The bar shows the first joint with a target; the others follow as numbers.
        joint = next((j for j in self.target_rom if j in rep["rom"]), next(iter(rep["rom"]), None))
        if joint is None:
            return
        target = self.target_rom.get(joint)
        fraction = rep["rom"][joint] / target if target else 1.0
        label = f"{joint} {rep['rom'][joint]:5.1f}°" + (f"/{target:.0f}°" if target else "")
        kind = "partial" if rep["partial"] else f"score {rep['score']:3.0f}"
        self._print(f"  rep {rep['index']:>2} {rep['side']:<5} {bar(fraction)} {label}  {kind}")

    def _on_status(self, sample: zenoh.Sample) -> None:
        status = json.loads(sample.payload.to_bytes())
        self._progress = f"{status['reps_done']}/{status['reps_target']} reps"
        if status["state"] == "finished":
            self.finished.set()

    def _on_summary(self, sample: zenoh.Sample) -> None:
        self.summary = json.loads(sample.payload.to_bytes())
        self.finished.set()

    def wait_for_all_reps(self, timeout_s: float) -> None:
        """Until the summary is in and every repetition it lists has been drawn (they travel on other keys)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.summary is not None and {r["index"] for r in self.summary["reps"]} <= self.drawn:
                return
            time.sleep(0.02)

    def print_summary(self) -> None:
        if self.summary is None:
            self._print("no summary received")
            return
        s = self.summary
        mean = "-" if s["score_mean"] is None else f"{s['score_mean']:.0f}"
        self._print(
            f"set done: {s['counted']}/{s['reps_target']} repetitions counted, {s['partial']} partial, mean score {mean}"
        )
        for joint, best in s["rom_best"].items():
            target = s["target_rom"].get(joint)
            self._print(f"  best {joint:<16} {best:5.1f}°" + (f" (target {target:.0f}°)" if target else ""))

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()


def run(args: argparse.Namespace, out: TextIO = sys.stdout) -> int:
    if args.offline:
        return _run_offline(args, out)
    from kinescore.cli import CliError
    from kinescore.transport.client import ControlRefused, session_summaries, start_session
    from kinescore.transport.sensor import publish_frames, scripted_frames, sensor_publisher
    from kinescore.transport.service import Service

    if args.reps < 1 or args.speed <= 0:
        raise CliError("--reps must be at least 1 and --speed positive")
    print(f"scripting a session of {args.reps} × {args.exercise} (seed {args.seed}) ...", file=out, flush=True)
    frames = scripted_frames(args.exercise, args.reps, args.seed)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    service_z = open_session(zenoh_config("peer", listen=[endpoint]))
    client_z = open_session(zenoh_config("peer", connect=[endpoint]))
    sensor_z = open_session(zenoh_config("peer", connect=[endpoint]))
    service = Service(service_z, frame_rate_hz=10.0)
    client = TerminalClient(client_z, out)
    stop = threading.Event()
    sensor: threading.Thread | None = None
    try:
        try:
            reply = start_session(client_z, sensor_id=SENSOR_ID, exercise=args.exercise, set={"reps": args.reps})
        except ControlRefused as exc:
            raise CliError(str(exc)) from None
        summary = session_summaries(client_z, reply.session_id)
        client.follow(reply.session_id, summary[0].target_rom if summary else {})
        print(
            f"service on {endpoint}; session {reply.session_id[:8]}: {args.exercise}, {args.reps} repetitions; "
            f"sensor '{SENSOR_ID}' streaming {len(frames)} frames at {SENSOR_RATE_HZ * args.speed:.0f} Hz",
            file=out,
            flush=True,
        )
        publisher = sensor_publisher(sensor_z, SENSOR_ID)
        rate = SENSOR_RATE_HZ * args.speed
        sensor = threading.Thread(target=publish_frames, args=(publisher, frames, rate, stop), daemon=True)
        sensor.start()
        while not client.finished.is_set() and sensor.is_alive():
            client.finished.wait(0.1)
        if not client.finished.is_set():  # the recording ended before the set: finish the session by hand
            time.sleep(0.5)
            service.stop_session(reply.session_id)
        client.finished.wait(2.0)
        client.wait_for_all_reps(timeout_s=1.0)
        client.print_summary()
    finally:
        stop.set()
        if sensor is not None:
            sensor.join(2.0)  # it must not put on a closed session
        client.close()
        service.close(drain_s=0.2)
        for zsession in (sensor_z, client_z, service_z):
            zsession.close()
    return 0


def _run_offline(args: argparse.Namespace, out: TextIO) -> int:
    """The scripted demo without Zenoh (the one-frame fit of kinescore.synth.demo)."""
    from kinescore.synth.demo import run_demo

    run_demo(args.exercise, args.reps, args.seed, out=out)
    return 0
