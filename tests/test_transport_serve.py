"""`kinescore serve` as a process: clean SIGTERM shutdown, and the example game clients against it.

The Python client (examples/game_client.py) and the Rust client (examples/rust_client, built with
cargo into ~/.cache/kinescore/rust-target so that repeated runs are fast) must print the same score
lines, one per repetition the summary lists.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import zenoh

from kinescore import messages as msg
from kinescore.transport import keys, loopback_endpoint, open_session, zenoh_config
from kinescore.transport.client import session_summaries, stop_session
from kinescore.transport.sensor import publish_frames, scripted_frames, sensor_publisher

REPO = Path(__file__).resolve().parent.parent
RUST_CLIENT = REPO / "examples" / "rust_client"
RUST_TARGET = Path(os.environ.get("KINESCORE_RUST_TARGET", Path.home() / ".cache" / "kinescore" / "rust-target"))


class Serve:
    """`kinescore serve` in a child process, with its stdout lines collected."""

    def __init__(self, tmp_path: Path, *extra: str) -> None:
        self.endpoint = loopback_endpoint()
        self.log = tmp_path / "sessions.jsonl"
        command = [
            sys.executable,
            "-m",
            "kinescore",
            "serve",
            "--listen",
            self.endpoint,
            "--log",
            str(self.log),
            *extra,
        ]
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        for line in self.process.stdout:
            self.lines.append(line.strip())
            if "ready" in line:
                break
        else:
            pytest.fail(f"serve did not start: {self.process.stderr.read()}")

    def stop(self) -> tuple[int, float]:
        started = time.monotonic()
        self.process.send_signal(signal.SIGTERM)
        code = self.process.wait(10)
        return code, time.monotonic() - started


@pytest.fixture(scope="module")
def squat_frames() -> list:
    return scripted_frames("deep_squat", reps=2, seed=5)


@pytest.fixture()
def serve(tmp_path) -> Iterator[Serve]:
    server = Serve(
        tmp_path, "--sensor", "kinect", "--exercise", "deep_squat", "--session-id", "sess-1", "--set", "reps=2"
    )
    yield server
    if server.process.poll() is None:
        server.process.kill()
        server.process.wait()


def collect(zsession: zenoh.Session, key: str) -> list[dict]:
    items: list[dict] = []
    zsession.declare_subscriber(key, lambda s: items.append(json.loads(s.payload.to_bytes())))
    return items


def test_sigterm_publishes_final_summary_and_exits_0_within_2s(serve: Serve, squat_frames: list) -> None:
    assert "session sess-1 started: deep_squat on sensor kinect" in serve.lines
    with open_session(zenoh_config("peer", connect=[serve.endpoint])) as game:
        summaries, status = collect(game, keys.ALL_SUMMARIES), collect(game, keys.ALL_STATUS)
        tokens: list[tuple[str, str]] = []
        game.liveliness().declare_subscriber(
            keys.ALL_SESSIONS_LIVELINESS, lambda s: tokens.append((str(s.kind), str(s.key_expr))), history=True
        )
        publish_frames(sensor_publisher(game, "kinect"), squat_frames[:90], rate_hz=300)
        deadline = time.monotonic() + 10
        while session_summaries(game, "sess-1")[0].frames < 90 and time.monotonic() < deadline:
            time.sleep(0.05)
        code, took = serve.stop()
        time.sleep(0.3)
        assert code == 0 and took < 2.0, (code, took, serve.process.stderr.read())
        assert [s["session_id"] for s in summaries] == ["sess-1"]
        assert summaries[0]["state"] == "finished" and summaries[0]["frames"] == 90
        assert status[-1]["state"] == "finished"
        assert tokens[-1] == ("SampleKind.DELETE", keys.SESSION_LIVELINESS.format(session_id="sess-1"))
    (logged,) = [json.loads(line) for line in serve.log.read_text().splitlines()]
    assert (
        msg.SummaryMessage.model_validate(logged).model_dump()
        == msg.SummaryMessage.model_validate(summaries[0]).model_dump()
    )


def rust_client_binary() -> Path:
    if shutil.which("cargo") is None:
        pytest.skip("cargo is not installed: the Rust example client cannot be built")
    env = {**os.environ, "CARGO_TARGET_DIR": str(RUST_TARGET)}
    build = subprocess.run(
        ["cargo", "build", "--release", "--quiet"],
        cwd=RUST_CLIENT,
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert build.returncode == 0, build.stderr[-3000:]
    return RUST_TARGET / "release" / "kinescore-rust-client"


def start_client(command: list[str]) -> tuple[subprocess.Popen, threading.Event]:
    """A client process, and an event set once it says it is listening (it prints that on stderr)."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    listening = threading.Event()

    def watch() -> None:
        for line in process.stderr:
            if "listening" in line:
                listening.set()

    threading.Thread(target=watch, daemon=True).start()
    return process, listening


# The Rust client's cold build takes 10-30 min on this 2-core machine: it runs in `make test-clients`
# (marker "clients"), not in `make test`.
@pytest.mark.parametrize("client", ["python", pytest.param("rust", marks=pytest.mark.clients)])
def test_example_client_prints_a_line_per_repetition(serve: Serve, squat_frames: list, client: str) -> None:
    sys.path.insert(0, str(REPO / "examples"))
    try:
        from game_client import rep_line
    finally:
        sys.path.pop(0)
    if client == "python":
        command = [sys.executable, str(REPO / "examples" / "game_client.py")]
    else:
        command = [str(rust_client_binary())]
    process, listening = start_client([*command, "--connect", serve.endpoint, "--sessions", "1"])
    assert listening.wait(20), "the client did not start"
    time.sleep(0.3)  # its subscriptions reach the service
    with open_session(zenoh_config("peer", connect=[serve.endpoint])) as sensor:
        publish_frames(sensor_publisher(sensor, "kinect"), squat_frames, rate_hz=300)
        time.sleep(0.5)
        # The set (2 repetitions) is complete if the Session counted both; finish it either way.
        summary = stop_session(sensor, "sess-1")
        out, _ = process.communicate(timeout=30)
    assert process.returncode == 0
    printed = [line for line in out.splitlines() if "  rep " in line]
    expected = [rep_line({**r.model_dump(), "session_id": "sess-1"}) for r in summary.reps]
    assert summary.state == "finished" and len(expected) >= 1
    assert printed == expected
    assert f"sess-1  finished  {summary.counted}/2 reps" in out.splitlines()


def test_replay_feeds_serve_and_the_game_client_prints_every_repetition(serve: Serve, tmp_path: Path) -> None:
    """The README's flow with the repo alone: serve, the example client, and `kinescore replay` of a recording."""
    from kinescore import Session, read_recording, synthesize, write_jsonl

    recording_path = tmp_path / "squats.jsonl"
    write_jsonl(synthesize("deep_squat", reps=2, seed=5).recording, recording_path)
    client, listening = start_client(
        [sys.executable, str(REPO / "examples" / "game_client.py"), "--connect", serve.endpoint, "--sessions", "1"]
    )
    assert listening.wait(20), "the client did not start"
    replay = subprocess.run(
        [sys.executable, "-m", "kinescore", "replay", str(recording_path), "--sensor", "kinect"]
        + ["--rate", "300", "--connect", serve.endpoint, "--mode", "peer"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert replay.returncode == 0, replay.stderr
    frames = read_recording(recording_path).frames
    assert f"sent {len(frames)} frames" in replay.stderr
    with open_session(zenoh_config("peer", connect=[serve.endpoint])) as game:
        # The service finishes a session when its set is done (2 repetitions here), as the offline one says.
        offline = Session("deep_squat", overrides={"reps": 2})
        for frame in frames:
            if offline.done:
                break
            offline.push(frame)
        expected = offline.finish()
        deadline = time.monotonic() + 10
        while session_summaries(game, "sess-1")[0].frames < expected.frames and time.monotonic() < deadline:
            time.sleep(0.05)
        summary = session_summaries(game, "sess-1")[0]
    out, _ = client.communicate(timeout=30)
    assert summary.state == "finished" and summary.frames == expected.frames
    assert [(r.index, r.side, r.partial) for r in summary.reps] == [(r.index, r.side, r.partial) for r in expected.reps]
    assert summary.counted == expected.counted == 2
    printed = [line for line in out.splitlines() if "  rep " in line]
    assert len(printed) == len(summary.reps)


def test_replay_loop_carries_the_times_on() -> None:
    from kinescore.sensors.frame import Frame
    from kinescore.transport.replay import looped

    frames = [Frame(1.0 + k / 30, np.zeros((25, 3)), np.full(25, 2, dtype=np.int8)) for k in range(30)]
    times = [f.t for f, _ in zip(looped(frames, 1 / 30, loop=True), range(95), strict=False)]
    assert len(times) == 95 and all(b - a == pytest.approx(1 / 30) for a, b in zip(times, times[1:], strict=False))
    assert [f.t for f in looped(frames, 1 / 30, loop=False)] == [f.t for f in frames]


def test_ready_line_names_the_endpoints_of_a_config_file(tmp_path: Path) -> None:
    endpoint = loopback_endpoint()
    config = tmp_path / "zenoh.json5"
    config.write_text(json.dumps({"mode": "router", "listen": {"endpoints": [endpoint]}}))
    command = [sys.executable, "-m", "kinescore", "serve", "--config", str(config), "--no-log"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert process.stdout is not None
        ready = process.stdout.readline()
        assert f"ready (router, listen {endpoint});" in ready, ready  # was "(router, scouting)"
    finally:
        process.kill()
        process.wait()
