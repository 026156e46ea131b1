"""`kinescore bench {speed,accuracy,latency,real,centres,continuity}`: every benchmark, one sub-command each.

speed: one CEKF step against filterpy's EKF step (kinescore.bench.speed); accuracy: five methods on
scripted sessions (kinescore.bench.accuracy); latency: the live service over Zenoh, one session and a
ramp of sessions (kinescore.bench.latency); real: repetitions, sides and ROM on real recordings
(kinescore.bench.real); centres: the Kinect's joint centres against Vicon's (kinescore.bench.centres);
continuity: jumps of the shoulder angles on real recordings (kinescore.bench.continuity).

This module only declares the options: each bench's code is imported when it runs, so that
`kinescore --help` stays fast.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from kinescore.bench import KINDS, RAMP


def register(subparsers: argparse._SubParsersAction) -> None:
    bench = subparsers.add_parser(
        "bench",
        help="benchmarks: filter speed and accuracy, live latency, real recordings",
        description="\n\n".join(__doc__.split("\n\n")[:2]),
    )
    which = bench.add_subparsers(dest="which", metavar="BENCH", required=True)

    speed = which.add_parser("speed", help="one CEKF step vs filterpy's EKF step (µs per frame)")
    _json_flag(speed)
    speed.add_argument("--frames", type=int, default=3000, help="frames to time (default 3000)")
    speed.add_argument(
        "--sessions",
        type=int,
        default=0,
        help="also a worker's whole per-frame work on this many sessions stepped in turn (bench_worker)",
    )
    _variant(speed)
    speed.set_defaults(func=_speed)

    accuracy = which.add_parser("accuracy", help="RMSD/CC of five methods on scripted sessions (≈ 1 min)")
    _json_flag(accuracy)
    _variant(accuracy)
    accuracy.add_argument("--markdown", default=None, help="also write the tables to this file")
    accuracy.set_defaults(func=_accuracy)

    latency = which.add_parser("latency", help="end-to-end latency and sessions sustained by `kinescore serve`")
    _json_flag(latency)
    latency.add_argument("--frames", type=int, default=3000, help="frames of the one-session run (default 3000)")
    latency.add_argument("--rate", type=float, default=30.0, help="frames per second per sensor (default 30)")
    latency.add_argument("--ramp", default=",".join(map(str, RAMP)), help="session counts to try, in order")
    latency.add_argument("--step-s", type=float, default=5.0, help="seconds per ramp level (default 5)")
    latency.add_argument(
        "--behind-ms", type=float, default=100.0, help="median latency at a level's end above this = behind"
    )
    latency.add_argument("--threads", type=int, default=None, help="the service's frame threads (its default)")
    latency.add_argument(
        "--poll-ms", type=float, default=None, help="the service's poll after a frame (serve --poll-ms; its default)"
    )
    latency.add_argument("--skip-single", action="store_true", help="only the ramp")
    latency.add_argument(
        "--workers", type=int, default=None, metavar="N", help="ramp `serve --workers 1` and `--workers N` instead"
    )
    latency.set_defaults(func=_latency)

    real = which.add_parser("real", help="repetitions, sides and ROM on UI-PRMD and KERAAL recordings")
    real.add_argument(
        "--json", nargs="?", const=True, default=False, metavar="OUT", help="print one JSON object, or write it to OUT"
    )
    real.add_argument("--data", type=Path, default=None, help="the shared data sets root (UI-PRMD/, KERAAL/)")
    real.add_argument("--exercises", default=None, help="comma-separated exercise ids (default: all UI-PRMD)")
    real.add_argument("--subjects", default="1,2", help="UI-PRMD subjects (default 1,2)")
    real.add_argument("--kinds", default=",".join(KINDS), help="session kinds, comma-separated (default: all)")
    real.add_argument("--devices", default="kinect,vicon", help="kinect (CEKF) and/or vicon (marker geometry)")
    real.set_defaults(func=_real)

    continuity = which.add_parser(
        "continuity",
        help="jumps of the CEKF's shoulder angles on real shoulder recordings (UI-PRMD m07-m10, KERAAL ELK)",
    )
    continuity.add_argument("--data", type=Path, required=True, help="the shared data sets root (UI-PRMD/, KERAAL/)")
    continuity.add_argument("--subjects", default="1,2", help="UI-PRMD subjects (default 1,2)")
    continuity.add_argument("--jump-deg", type=float, default=15.0, help="a jump larger than this is a violation")
    continuity.add_argument(
        "--reference",
        action="store_true",
        help="also the elevation RMSD against Vicon on m07 and m10 (reference fits: slow)",
    )
    continuity.add_argument("--json", default=None, metavar="OUT", help="write the JSON result to OUT")
    continuity.set_defaults(func=_continuity)

    centres = which.add_parser("centres", help="Kinect v2 joint centres against Vicon, per UI-PRMD movement")
    centres.add_argument("--data", type=Path, required=True, help="the shared data sets root (or UI-PRMD/ itself)")
    centres.add_argument("--subjects", default="1,2", help="UI-PRMD subjects (default 1,2)")
    centres.add_argument("--figure", type=Path, default=None, help="also draw the figure to this PNG")
    centres.add_argument("--json", default=None, metavar="OUT", help="write the JSON result to OUT")
    centres.set_defaults(func=_centres)

    sensors = which.add_parser("sensors", help="KERAAL: the CEKF on BlazePose and on Kinect v2 input against Vicon")
    sensors.add_argument("--data", type=Path, required=True, help="the shared data sets root (or KERAAL/ itself)")
    sensors.add_argument("--r-fit", action="store_true", help="print the fitted BlazePose R (kinds/mediapipe.yaml)")
    sensors.add_argument("--blazepose-kind", default="mediapipe", help="sensor kind whose R the BlazePose run uses")
    sensors.add_argument("--json", default=None, metavar="OUT", help="write the JSON result to OUT")
    sensors.set_defaults(func=_sensors)


def _json_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _variant(parser: argparse.ArgumentParser) -> None:
    # No `choices`: they live with the model (Pinocchio), which --help must not import; BodyModel
    # names the known variants when one is mistyped.
    parser.add_argument("--variant", default=None, help="model variant (default: the model's default)")


def _print(result: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:28s} {value}")


def _default_variant(variant: str | None) -> str:
    from kinescore.model import DEFAULT_VARIANT

    return variant or DEFAULT_VARIANT


def _speed(args: argparse.Namespace) -> int:
    from kinescore.extras import require_extra

    require_extra("bench", "kinescore bench speed")
    from kinescore.bench.speed import bench_speed

    if args.frames < 1:
        raise ValueError(f"--frames must be positive, got {args.frames}")
    if args.sessions < 0:
        raise ValueError(f"--sessions must be 0 (off) or positive, got {args.sessions}")
    result: dict = bench_speed(args.frames, _default_variant(args.variant))
    if args.sessions:
        from kinescore.bench.speed import bench_worker

        result["worker"] = bench_worker(args.sessions)
    _print(result, args.json)
    return 0


def _accuracy(args: argparse.Namespace) -> int:
    from kinescore.bench.accuracy import bench_accuracy, markdown
    from kinescore.terminal import progress

    variant = _default_variant(args.variant)
    result = bench_accuracy(variant, track=progress)
    if args.markdown:
        command = f"kinescore bench accuracy --variant {variant} --markdown {args.markdown}"
        with open(args.markdown, "w", encoding="utf-8") as handle:
            handle.write(markdown(result, command))
    _print(result, args.json)
    return 0


def _latency(args: argparse.Namespace) -> int:
    from kinescore.bench.latency import bench_latency

    try:
        ramp = tuple(int(n) for n in str(args.ramp).split(",") if n.strip())
    except ValueError:
        raise ValueError(f"--ramp takes comma-separated session counts, got {args.ramp!r}") from None
    result = bench_latency(
        args.frames,
        args.rate,
        ramp,
        args.step_s,
        args.behind_ms,
        args.skip_single,
        log=sys.stderr,
        threads=args.threads,
        workers=args.workers,
        poll_ms=args.poll_ms,
    )
    _print(result, args.json)
    return 0


def _listed(option: str, text: str, known: Sequence[str]) -> tuple[str, ...]:
    """A comma-separated option's values, each one of `known` (else a ValueError naming them)."""
    values = tuple(v for v in text.split(",") if v)
    unknown = [v for v in values if v not in known]
    if unknown or not values:
        raise ValueError(f"{option}: unknown {', '.join(unknown) or 'empty list'}; known: {', '.join(known)}")
    return values


def _subjects(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(s) for s in text.split(",") if s)
    except ValueError:
        raise ValueError(f"--subjects takes comma-separated subject numbers, got {text!r}") from None


def _centres(args: argparse.Namespace) -> int:
    from kinescore.bench.centres import bench_centres, table
    from kinescore.terminal import progress

    result = bench_centres(args.data, _subjects(args.subjects), figure=args.figure, track=progress)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(table(result))
    return 0


def _continuity(args: argparse.Namespace) -> int:
    from kinescore.bench.continuity import bench_continuity, table
    from kinescore.terminal import progress

    result = bench_continuity(
        args.data, _subjects(args.subjects), reference=args.reference, jump_deg=args.jump_deg, track=progress
    )
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(table(result))
    return 0


def _sensors(args: argparse.Namespace) -> int:
    from kinescore.bench.sensors import bench_sensors, fit_r, keraal_root, table
    from kinescore.sensors.mapping import MODEL_JOINT_CENTRES
    from kinescore.terminal import progress

    if args.r_fit:
        for name, row in zip(MODEL_JOINT_CENTRES, fit_r(keraal_root(args.data)), strict=True):
            print(f"    {name}: [{row[0]:.4f}, {row[1]:.4f}, {row[2]:.4f}]")
        return 0
    result = bench_sensors(args.data, args.blazepose_kind, track=progress)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(table(result))
    return 0


def _real(args: argparse.Namespace) -> int:
    if args.data is None:
        raise ValueError("bench real needs --data DIR (holding UI-PRMD/ and KERAAL/)")
    devices = _listed("--devices", args.devices, ("kinect", "vicon"))
    kinds = _listed("--kinds", args.kinds, KINDS)
    subjects = _subjects(args.subjects)
    from kinescore.bench.real import bench_real, table
    from kinescore.terminal import log_stream, progress

    exercises = [e for e in args.exercises.split(",") if e] if args.exercises else None
    result = bench_real(args.data, exercises, subjects, kinds, devices, log=log_stream(), track=progress)
    if args.json is True:
        print(json.dumps(result))
    elif args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    for device in ("kinect", "vicon"):
        print(f"\n{device}:\n" + table(result, device))
    return 0
