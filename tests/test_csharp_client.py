"""The C# client (examples/csharp) against a live `kinescore serve`: built by scripts/build_csharp.sh
(cached: the native library shares cargo's target with the Rust client), run under Mono, it must print
exactly the lines of examples/game_client.py's rep_line() for the summary's repetitions, and read
messages from a newer protocol (an unknown field, an unknown event type, an event without a type)
without a complaint, while a payload that is not JSON is reported.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from kinescore.transport import keys, open_session, zenoh_config
from kinescore.transport.client import query_json, session_summaries, stop_session
from kinescore.transport.sensor import publish_frames, scripted_frames, sensor_publisher
from test_transport_serve import Serve
from test_web_client import build

pytestmark = pytest.mark.clients

REPO = Path(__file__).resolve().parent.parent
OUT = Path(os.environ.get("KINESCORE_CSHARP_OUT", Path.home() / ".cache" / "kinescore" / "csharp"))

# Messages of a later protocol, on a session of their own: docs/protocol.md lets fields and event
# types be added without a new schema version, so a client must read past them.
FUTURE = "future-1"
FUTURE_REP = {
    "schema": 1,
    "session_id": FUTURE,
    "exercise": "deep_squat",
    "index": 7,
    "side": "left",
    "t_start": 1.0,
    "t_end": 3.5,
    "t_peak": 2.2,
    "duration": 2.5,
    "rom": {"knee_angle_r": 0.15, "knee_angle_l": 116.85, "hip_flexion_l": 99.95},
    "partial": True,
    "score": 48.25,
    "score_parts": {"total": 48.25, "rom": 50.0, "tempo": None, "symmetry": None, "hold": None, "penalties": []},
    "partial_reason": {"code": "too_shallow", "text": "go deeper"},  # unknown to the client
    "coach_note": [1, {"nested": None}],  # unknown to the client
}
FUTURE_STATUS = {
    "schema": 1,
    "session_id": FUTURE,
    "state": "running",
    "reps_done": 1,
    "reps_target": 3,
    "score": None,
    "t": 4.0,
    "progress": {"phase": "moving_out", "fraction": 0.4},  # unknown to the client
}
FUTURE_EVENTS = [
    {"schema": 1, "session_id": FUTURE, "event": {"type": "cue_v9", "t": 4.1, "code": "knees_apart", "text": "x"}},
    {"schema": 1, "session_id": FUTURE, "event": {"t": 4.2, "reason": "an event without a type"}},
    {
        "schema": 1,
        "session_id": FUTURE,
        "event": {"type": "rep_started", "t": 4.3, "index": 8, "side": "left", "t_start": 4.25, "intensity": "high"},
    },
]


def csharp_example(capsys: pytest.CaptureFixture[str]) -> tuple[list[str], float]:
    """The command running the console example, and how long the (cached) build took."""
    for tool, package in (("cargo", "Rust (rustup)"), ("mcs", "mono-mcs"), ("mono", "mono-runtime")):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed ({package}): the C# example client cannot be built")
    started = time.monotonic()
    example = build("build_csharp.sh", capsys)  # its progress on the terminal: a cold zenoh build is long
    took = time.monotonic() - started
    assert example == OUT / "kinescore-example.exe" and example.is_file()
    for laid_out in (
        "package.json",
        "Runtime/Kinescore.Runtime.asmdef",
        "Runtime/KinescoreClient.cs",
        "Samples~/Listener/KinescoreListener.cs",
        "Plugins/Linux/x86_64/libkinescore_native.so",
    ):
        assert (OUT / "unity" / "com.kinescore.client" / laid_out).is_file(), laid_out
    return ["mono", str(example)], took


def start_collecting(command: list[str]) -> tuple[subprocess.Popen, threading.Event, threading.Thread, list[str]]:
    """A client process, an event set once it says (on stderr) that it listens, the thread reading its
    stderr, and the lines read there."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    listening, errors = threading.Event(), []

    def read() -> None:
        for line in process.stderr:
            errors.append(line.rstrip("\n"))
            if "listening" in line:
                listening.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    return process, listening, reader, errors


def test_csharp_client_prints_a_line_per_repetition_and_reads_past_newer_messages(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sys.path.insert(0, str(REPO / "examples"))
    try:
        from game_client import rep_line, status_line
    finally:
        sys.path.pop(0)
    command, build_s = csharp_example(capsys)
    serve = Serve(tmp_path)  # no session yet: the C# client starts it
    process = None
    try:
        # The control queries from C#: the exercises on offer, and a start the service refuses.
        offered = subprocess.run([*command, "--connect", serve.endpoint, "--profiles"], capture_output=True, text=True)
        with open_session(zenoh_config("peer", connect=[serve.endpoint])) as game:
            ((_, profiles),) = query_json(game, keys.PROFILES)
        assert offered.returncode == 0, offered.stderr
        assert offered.stdout.splitlines() == [f"{p['id']}  {p['name']}" for p in profiles["profiles"]]
        refused = subprocess.run(
            [*command, "--connect", serve.endpoint, "--start", "kinect/squat"], capture_output=True
        )
        assert refused.returncode == 1 and b"refused: unknown_exercise: unknown exercise 'squat'" in refused.stderr

        started = time.monotonic()
        process, listening, reader, errors = start_collecting(
            [*command, "--connect", serve.endpoint, "--sessions", "1"]
            + ["--start", "kinect/deep_squat", "--set", "reps=2", "--session-id", "sess-1"]
        )
        assert listening.wait(20), "the C# client did not start"
        future_keys = {
            kind: key.format(session_id=FUTURE)
            for kind, key in (("rep", keys.SESSION_REP), ("status", keys.SESSION_STATUS), ("event", keys.SESSION_EVENT))
        }
        with open_session(zenoh_config("peer", connect=[serve.endpoint])) as game:
            deadline = time.monotonic() + 20
            while not session_summaries(game, "sess-1") and time.monotonic() < deadline:
                time.sleep(0.05)  # until the client's start request has been served
            assert session_summaries(game, "sess-1"), errors
            game.put(future_keys["rep"], json.dumps(FUTURE_REP))
            game.put(future_keys["status"], json.dumps(FUTURE_STATUS))
            for event in FUTURE_EVENTS:
                game.put(future_keys["event"], json.dumps(event))
            game.put(future_keys["rep"], b"{not json")
            publish_frames(sensor_publisher(game, "kinect"), scripted_frames("deep_squat", reps=2, seed=5), rate_hz=300)
            time.sleep(0.5)
            # The set (2 repetitions) is complete if the Session counted both; finish it either way.
            summary = stop_session(game, "sess-1")
        process.wait(timeout=30)  # it exits by itself once the session has finished
        out = process.stdout.read()  # a few kB: the pipe held them
        reader.join(5)
        run_s = time.monotonic() - started
    finally:
        for child in (process, serve.process):
            if child is not None and child.poll() is None:
                child.kill()
                child.wait()
    print(f"C# client: build (cached or not) {build_s:.1f} s, run {run_s:.1f} s")
    assert process.returncode == 0, errors
    lines = out.splitlines()
    expected = [rep_line({**r.model_dump(), "session_id": "sess-1"}) for r in summary.reps]
    assert summary.state == "finished" and len(expected) >= 1
    assert [line for line in lines if line.startswith("sess-1  rep ")] == expected
    assert "started sess-1" in lines and "sess-1  waiting  0/2 reps" in lines  # it subscribed before it started
    assert f"sess-1  finished  {summary.counted}/2 reps" in lines
    # The newer messages: read as the Python client reads them, extra fields ignored ...
    assert sorted(line for line in lines if line.startswith(FUTURE)) == sorted(
        [
            rep_line(FUTURE_REP),
            status_line(FUTURE_STATUS),
            f"{FUTURE}  event rep_started",  # ... and events of an unknown type, or none, skipped
        ]
    )
    # ... with not one complaint, while the payload that is not JSON was reported.
    complaints = [line for line in errors if "cannot decode" in line]
    assert complaints == [f"{future_keys['rep']}: cannot decode: JSON: expected a field name at character 1"]
