"""The browser client (examples/web) against a live service, in headless Chromium.

The router (scripts/build_router.sh: zenoh with the remote-api plugin linked in) and the page
(scripts/build_web.sh: TypeScript + zenoh-ts, bundled) are built, both cached; then the router,
`kinescore serve` connected to it, a static server for the page, Chromium on the page
(examples/web/read_page.mjs), and `kinescore replay` of a scripted recording. The repetitions read off
the page's DOM must be the service's summary's: same count, index, side, score and partial flag.

Marked `clients` (run by `make test-clients`, not `make test`): the router's cold build is 25-40 min.
Each step's time is printed; examples/web/README.md quotes them.
"""

from __future__ import annotations

import json
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from kinescore.transport import keys, loopback_endpoint, open_session, zenoh_config
from kinescore.transport.client import session_summaries, stop_session
from kinescore.transport.config import free_port

pytestmark = pytest.mark.clients

REPO = Path(__file__).resolve().parent.parent
WEB = REPO / "examples" / "web"
CHROMIUM = Path("/usr/bin/chromium")
SESSION_ID = "web-1"
REPS = 3
CUES_SHOWN = 5  # the page keeps the newest five (view.ts)
REPLAY_RATE_HZ = 90  # 3x the recording's 30 Hz: the test is short and the page still sees every frame


class Step:
    """Wall-clock times of the test's steps, printed at the end (the README's figures)."""

    def __init__(self) -> None:
        self.times: list[tuple[str, float]] = []
        self._start = time.monotonic()

    def done(self, name: str) -> None:
        now = time.monotonic()
        self.times.append((name, now - self._start))
        self._start = now

    def report(self) -> str:
        return "\n".join(f"  {name:<44} {seconds:7.1f} s" for name, seconds in self.times)


def build(script: str, capsys: pytest.CaptureFixture[str]) -> Path:
    """Runs a build script with its progress on the terminal; returns the path it prints last."""
    with capsys.disabled():
        print(f"\n{script}:", flush=True)
        done = subprocess.run([str(REPO / "scripts" / script)], stdout=subprocess.PIPE, text=True, timeout=3600)
    assert done.returncode == 0, f"{script} failed (its output is above)"
    return Path(done.stdout.strip().splitlines()[-1])


def wait_for_port(port: int, process: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert process.poll() is None, f"{process.args[0]} exited with {process.returncode}"
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    pytest.fail(f"nothing listens on port {port} after {timeout_s} s ({process.args[0]})")


def wait_for_line(process: subprocess.Popen, stream: str, text: str, timeout_s: float) -> list[str]:
    """Lines of the process's stdout or stderr up to the first containing `text` (fails after timeout_s)."""
    lines: list[str] = []
    found = threading.Event()

    def read() -> None:
        for line in getattr(process, stream):
            lines.append(line.rstrip())
            if text in line:
                found.set()
                return

    threading.Thread(target=read, daemon=True).start()
    if not found.wait(timeout_s):
        process.kill()
        rest = process.stderr.read() if stream == "stdout" else ""
        pytest.fail(f"{process.args[:3]} did not print {text!r} in {timeout_s} s: {lines} {rest}")
    return lines


@pytest.fixture()
def processes() -> Iterator[list[subprocess.Popen]]:
    """The processes a test starts; stopped (SIGTERM, then kill) in reverse order at the end."""
    started: list[subprocess.Popen] = []
    yield started
    for process in reversed(started):
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)
            try:
                process.wait(5)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_the_page_shows_the_services_repetitions(
    tmp_path: Path, processes: list[subprocess.Popen], capsys: pytest.CaptureFixture[str]
) -> None:
    for tool in ("cargo", "node", "npm"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed: the web client cannot be built")
    if not CHROMIUM.exists():
        pytest.skip(f"no Chromium at {CHROMIUM}")
    from kinescore import synthesize, write_jsonl

    steps = Step()
    router_binary = build("build_router.sh", capsys)
    steps.done("build the router (scripts/build_router.sh)")
    dist = build("build_web.sh", capsys)
    steps.done("build the page (scripts/build_web.sh)")
    recording = tmp_path / "squats.jsonl"
    write_jsonl(synthesize("deep_squat", reps=REPS, seed=5).recording, recording)

    endpoint, ws_port, http_port = loopback_endpoint(), free_port(), free_port()
    router = subprocess.Popen(
        [str(router_binary), "--config", str(WEB / "router" / "router.json5")]
        + ["--listen", endpoint, "--ws-port", f"127.0.0.1:{ws_port}"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    processes.append(router)
    wait_for_line(router, "stderr", "websocket on", 30)
    wait_for_port(ws_port, router, 30)
    steps.done("start the router")

    serve = subprocess.Popen(
        [sys.executable, "-m", "kinescore", "serve", "--mode", "client", "--connect", endpoint]
        + ["--sensor", "kinect", "--exercise", "deep_squat", "--session-id", SESSION_ID, "--set", f"reps={REPS}"]
        + ["--frame-rate", "30", "--log", str(tmp_path / "sessions.jsonl")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    processes.append(serve)
    wait_for_line(serve, "stdout", "ready", 60)
    steps.done("start kinescore serve (client of the router)")

    http = subprocess.Popen(
        [sys.executable, "-m", "http.server", str(http_port), "--bind", "127.0.0.1", "--directory", str(dist)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    processes.append(http)
    wait_for_port(http_port, http, 10)
    url = f"http://127.0.0.1:{http_port}/index.html?router=ws://127.0.0.1:{ws_port}"
    browser = subprocess.Popen(
        ["node", str(WEB / "read_page.mjs"), url, "--timeout", "90", "--chromium", str(CHROMIUM)]
        + ["--screenshot", str(tmp_path / "page.png")],
        cwd=WEB,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    processes.append(browser)
    wait_for_line(browser, "stdout", "ready", 60)
    time.sleep(0.3)  # the page's subscriptions reach the router
    steps.done("Chromium on the page, subscribed")

    with open_session(zenoh_config("client", connect=[endpoint])) as game:
        # The service's cue events, to hold against the page's (none until the service raises cues).
        events: list[dict] = []
        game.declare_subscriber(
            keys.session_key(keys.SESSION_EVENT, SESSION_ID), lambda s: events.append(json.loads(s.payload.to_bytes()))
        )
        replay = subprocess.run(
            [sys.executable, "-m", "kinescore", "replay", str(recording), "--sensor", "kinect"]
            + ["--rate", str(REPLAY_RATE_HZ), "--connect", endpoint, "--mode", "client"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert replay.returncode == 0, replay.stderr
        steps.done(f"kinescore replay at {REPLAY_RATE_HZ} Hz")
        # The set is complete when the service counted REPS repetitions; finish it either way.
        deadline = time.monotonic() + 10
        while session_summaries(game, SESSION_ID)[0].state != "finished" and time.monotonic() < deadline:
            time.sleep(0.1)
        summary = stop_session(game, SESSION_ID)
        time.sleep(0.3)  # the last events reach this subscriber too
    out, err = browser.communicate(timeout=120)
    steps.done("the page shows the finished set")
    assert browser.returncode == 0, f"{out}\n{err}"
    shown = json.loads(out.strip().splitlines()[-1])
    with capsys.disabled():
        rows = "\n".join(f"  {row['text']}" for row in shown["reps"])
        print(f"\nthe page's repetitions ({tmp_path / 'page.png'}):\n{rows}\n{shown['summary']['text']}")
        print(f"web client test steps:\n{steps.report()}", flush=True)
    assert shown["problems"] == [], shown["problems"]
    assert summary.state == "finished" and summary.counted == REPS, summary
    assert shown["session"] == SESSION_ID
    assert [(r["index"], r["side"], r["score"], r["partial"]) for r in shown["reps"]] == [
        (r.index, r.side, r.score, r.partial) for r in summary.reps
    ]
    assert all(row["source"] == "live" for row in shown["reps"]), "a repetition came only with the summary"
    assert shown["summary"]["counted"] == str(summary.counted)
    cues = [e["event"] for e in events if e["event"]["type"] == "cue"]
    newest_first = [{"code": c.get("code", ""), "text": c.get("text", c.get("code", "cue"))} for c in reversed(cues)]
    assert shown["cues"] == newest_first[:CUES_SHOWN]
    others = [e["event"]["type"] for e in reversed(events) if e["event"]["type"] != "cue"]
    assert "rep_started" in others and shown["events"] == others[:CUES_SHOWN]
    assert shown["status"]["state"] == "finished" and shown["status"]["repsDone"] == str(summary.counted)
    # The progress bar followed the frames: many positions, and a squat reaches well into its target.
    assert shown["fractions_seen"] >= 20 and shown["fraction_max"] > 0.6, shown
