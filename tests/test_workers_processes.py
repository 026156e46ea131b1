"""`kinescore serve --workers N` as processes on loopback (issue 13): placement over 3 workers; kill -9
of a worker in the middle of 20 sessions, and SIGUSR1 (the worker hands its sessions over); secure workers.

In the placement test the launcher is the Zenoh router; in the failover test the router is opened
from deploy/zenohd.json5 and the launcher only starts the workers (`--connect`, as with a zenohd).
The workers, the sensors and the game are the router's clients. The tests
print what they measure (the spread, the failover times, the counts): docs/deployment.md quotes
them. Each takes 30-60 s on the 2-core machine, so they carry the `service` marker (`make
test-service`).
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

import pytest
import zenoh

from kinescore import messages as msg
from kinescore.session import Session
from kinescore.transport import free_port, keys, loopback_endpoint, open_session, zenoh_config
from kinescore.transport.client import ControlRefused, Inbox, query_json, start_session, stop_session
from kinescore.transport.cluster import place
from kinescore.transport.deployment import SERVICE_CONFIG, Client, Deployment, make_deployment
from kinescore.transport.sensor import cached_sensor_publisher, publish_frames, scripted_frames, sensor_publisher

pytestmark = pytest.mark.service
ROUTER_CONFIG = Path(__file__).parents[1] / "deploy" / "zenohd.json5"


class Workers:
    """`kinescore serve --workers N` in a child process (its own process group, so that nothing outlives it)."""

    def __init__(
        self, tmp_path: Path, count: int, prefix: str, router: str | None = None, secure: Path | None = None
    ) -> None:
        """router: a Zenoh router's endpoint to connect the workers to; None: the launcher is the router
        (with `secure`, a deployment's: its TLS endpoint, mTLS and ACL)."""
        self.ids = [f"{prefix}-{i}" for i in range(count)]
        self.stderr_path = tmp_path / f"workers-{prefix}.err"
        command = [sys.executable, "-m", "kinescore", "serve", "--workers", str(count), "--worker-id", prefix]
        if secure is not None:
            self.endpoint = json.loads((secure / SERVICE_CONFIG).read_text())["listen"]["endpoints"][0]
            command += ["--secure", str(secure)]
        else:
            self.endpoint = router or loopback_endpoint()
            command += ["--connect" if router else "--listen", self.endpoint]
        command += ["--log", str(tmp_path / "sessions.jsonl")]
        command += ["--max-sessions-per-client", "500", "--idle-timeout", "0"]
        with self.stderr_path.open("w") as stderr:
            self.process = subprocess.Popen(
                command, stdout=subprocess.PIPE, stderr=stderr, text=True, start_new_session=True
            )
        assert self.process.stdout is not None
        give_up = threading.Timer(120.0, self.kill)  # not ready by then: its pipe closes and the test fails
        give_up.start()
        for line in self.process.stdout:
            if line.startswith("kinescore serve: ready"):  # the launcher's, not a worker's (`[id] ...`)
                give_up.cancel()
                break
        else:
            pytest.fail(f"serve --workers did not start: {self.stderr_path.read_text()[-3000:]}")
        threading.Thread(target=self.process.stdout.read, daemon=True).start()  # keep its pipe drained

    def loads(self, client: zenoh.Session) -> dict[str, dict]:
        return {body["worker_id"]: body for ok, body in query_json(client, keys.ALL_WORKERS) if ok}

    def terminate(self) -> int:
        self.process.send_signal(signal.SIGTERM)
        return self.process.wait(30)

    def kill(self) -> None:
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()


@pytest.fixture()
def launched() -> Iterator[list[Workers]]:
    started: list[Workers] = []
    yield started
    for workers in started:
        workers.kill()


def wait_for_workers(workers: Workers, client: zenoh.Session, timeout_s: float = 10.0) -> dict[str, dict]:
    deadline = time.monotonic() + timeout_s
    loads = workers.loads(client)
    while set(loads) != set(workers.ids) and time.monotonic() < deadline:
        time.sleep(0.1)
        loads = workers.loads(client)
    assert set(loads) == set(workers.ids), loads
    return loads


def test_100_starts_on_3_workers_make_100_sessions_spread_evenly(tmp_path: Path, launched: list[Workers]) -> None:
    workers = Workers(tmp_path, 3, "place")
    launched.append(workers)
    with open_session(zenoh_config("client", connect=[workers.endpoint])) as game:
        wait_for_workers(workers, game)
        sensors = [f"sensor-{i:03d}" for i in range(100)]
        replies = [start_session(game, sensor_id=s, exercise="deep_squat").session_id for s in sensors]
        assert len(set(replies)) == 100
        loads = workers.loads(game)
        running = {w: loads[w]["sessions"] for w in workers.ids}
        print(f"\nplacement of 100 starts on 3 workers: {running}")
        assert sum(running.values()) == 100  # each start made exactly one session
        assert all(abs(n - 100 / 3) <= 0.2 * 100 / 3 for n in running.values()), running
        by_hash = {w: sum(1 for s in sensors if place(s, workers.ids) == w) for w in workers.ids}
        print(f"(the sensors' owners by rendezvous hashing alone: {by_hash})")
        assert all(loads[w]["sensors"] == running[w] for w in workers.ids)  # subscribed to its own sensors only
        stopped = [stop_session(game, session_id) for session_id in replies]
        assert all(s.state == "finished" for s in stopped)
        assert sum(b["sessions"] for b in workers.loads(game).values()) == 0
    assert workers.terminate() == 0


class Received:
    """Every message on the sessions' keys with its arrival time (monotonic)."""

    def __init__(self, zsession: zenoh.Session) -> None:
        self.lock = threading.Lock()
        self.items: list[tuple[float, str, dict]] = []
        self.subscriber = zsession.declare_subscriber("kinescore/session/*/*", self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        kind = keys.chunk(str(sample.key_expr), 3)
        item = (time.monotonic(), kind, json.loads(sample.payload.to_bytes()))
        with self.lock:
            self.items.append(item)

    def of(self, kind: str, session_id: str | None = None) -> list[tuple[float, dict]]:
        with self.lock:
            return [(t, m) for t, k, m in self.items if k == kind and m.get("session_id", session_id) == session_id]


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGUSR1], ids=["kill -9", "SIGUSR1, a handover"])
def test_a_worker_that_dies_or_hands_over_moves_its_sessions_within_2_s_and_loses_no_repetition(
    tmp_path: Path, launched: list[Workers], how: signal.Signals
) -> None:
    # The router a deployment runs (deploy/zenohd.json5, as zenohd would), the workers connected to it.
    endpoint = loopback_endpoint()
    router = open_session(zenoh_config(None, listen=[endpoint], config_file=ROUTER_CONFIG))
    workers = Workers(tmp_path, 2, "fo", router=endpoint)
    launched.append(workers)
    scripts = [scripted_frames("deep_squat", reps=4, seed=seed) for seed in range(4)]
    sensors = [f"kinect-{i:02d}" for i in range(20)]
    frames = {s: scripts[i % len(scripts)] for i, s in enumerate(sensors)}
    with (
        open_session(zenoh_config("client", connect=[workers.endpoint])) as game,
        open_session(zenoh_config("client", connect=[workers.endpoint], timestamping=True)) as bridge,
    ):
        wait_for_workers(workers, game)
        received = Received(game)
        ids = {s: start_session(game, sensor_id=s, exercise="deep_squat", set={"reps": 10}).session_id for s in sensors}
        loads = workers.loads(game)
        victim = max(workers.ids, key=lambda w: loads[w]["sessions"])
        checkpoints = [body for ok, body in query_json(game, keys.ALL_CHECKPOINTS) if ok]
        moved_ids = {c["session_id"] for c in checkpoints if c["worker"] == victim}
        assert len(moved_ids) == loads[victim]["sessions"] >= 10
        publishers = {s: cached_sensor_publisher(bridge, s) for s in sensors}
        time.sleep(0.5)  # the publishers' caches known to the router
        threads = [
            threading.Thread(target=publish_frames, args=(publishers[s], frames[s], 30.0), daemon=True) for s in sensors
        ]
        for thread in threads:
            thread.start()
        time.sleep(6.0)  # a repetition or two into every session
        counted_before = {i: len(received.of("rep", i)) for i in moved_ids}
        os.kill(loads[victim]["pid"], how)
        killed_at = time.monotonic()
        for thread in threads:
            thread.join()
        time.sleep(2.0)
        summaries = {s: stop_session(game, ids[s]) for s in sensors}

    moved_after, resumed_after = {}, {}
    for session_id in moved_ids:
        moves = [(t, m["event"]) for t, m in received.of("event", session_id) if m["event"]["type"] == "session_moved"]
        assert len(moves) == 1, (session_id, moves)
        assert moves[0][1]["from_worker"] == victim and moves[0][1]["to_worker"] != victim
        moved_after[session_id] = moves[0][0] - killed_at
        later = [t for t, _ in received.of("frame", session_id) if t > moves[0][0]]
        resumed_after[session_id] = later[0] - killed_at
    print(
        f"\n{how.name} to {victim} ({len(moved_ids)} of 20 sessions): session_moved after "
        f"{min(moved_after.values()):.2f}-{max(moved_after.values()):.2f} s, first frame result after "
        f"{min(resumed_after.values()):.2f}-{max(resumed_after.values()):.2f} s; reps counted before the kill "
        f"{sum(counted_before.values())}"
    )
    assert max(resumed_after.values()) <= 2.0, resumed_after
    # Nothing counted is lost, and the whole run counts what the offline Session counts on the same frames.
    differences = []
    for sensor in sensors:
        summary = summaries[sensor]
        heard = sorted({m["index"] for _, m in received.of("rep", ids[sensor])})
        assert set(heard) <= {r.index for r in summary.reps}, (sensor, heard)
        offline = Session("deep_squat", session_id="offline", overrides={"reps": 10})
        for frame in frames[sensor]:
            offline.push(frame)
        expected = offline.finish()
        if (summary.counted, summary.partial, summary.frames) != (expected.counted, expected.partial, expected.frames):
            differences.append(
                (sensor, ids[sensor] in moved_ids, summary.counted, expected.counted, summary.frames, expected.frames)
            )
    print(f"counts equal to the offline Session's in {20 - len(differences)} of 20 sessions: {differences}")
    assert not differences
    assert all(isinstance(s, msg.SummaryMessage) and s.state == "finished" for s in summaries.values())
    assert workers.terminate() == 0
    router.close()


@pytest.mark.skipif(shutil.which("openssl") is None, reason="making certificates needs openssl")
def test_secure_workers_serve_games_through_the_acl(tmp_path: Path, launched: list[Workers]) -> None:
    # `serve --workers 2 --secure DIR`: the launcher is the deployment's TLS router with its ACL; each
    # worker connects to it with the service's own certificate. A game reaches its sessions on either
    # worker and no other game's, as with one secure service (tests/test_security_mtls.py).
    deployment = Deployment(
        clients=(
            Client("game-1", "game", sensors=("kinect-1", "kinect-3")),
            Client("game-2", "game", sensors=("kinect-2",)),
            Client("kinect-1", "sensor"),
            Client("admin", "admin"),
        ),
        port=free_port(),
    )
    directory = make_deployment(tmp_path / "deployment", deployment)
    workers = Workers(tmp_path, 2, "sec", secure=directory)
    launched.append(workers)

    def client(name: str) -> zenoh.Session:
        return open_session(zenoh_config(None, config_file=directory / "clients" / f"{name}.json5"))

    with client("game-1") as game, client("game-2") as intruder, client("kinect-1") as sensor, client("admin") as ops:
        wait_for_workers(workers, ops)  # the workers' tokens and load queryables pass the ACL
        reply = start_session(game, owner="game-1", sensor_id="kinect-1", exercise="deep_squat")
        other = start_session(game, owner="game-1", sensor_id="kinect-3", exercise="deep_squat")
        assert reply.session_id.startswith("game-1.") and other.session_id.startswith("game-1.")
        loads = workers.loads(ops)
        print(f"\nsecure workers: sessions per worker { ({w: b['sessions'] for w, b in loads.items()}) }")
        assert sum(b["sessions"] for b in loads.values()) == 2
        reps = Inbox(game, keys.SESSION_REP.format(session_id=reply.session_id))
        frames = scripted_frames("deep_squat", reps=1, seed=4)
        publish_frames(sensor_publisher(sensor, "kinect-1"), frames, rate_hz=40)  # under --secure's 60 Hz cap
        assert reps.wait_for(1, 20.0), "the game received no repetition of its session on a secure worker"
        with pytest.raises(ControlRefused, match="forbidden"):  # a worker still checks whose sensor it is
            start_session(intruder, owner="game-2", sensor_id="kinect-1", exercise="deep_squat")
        with pytest.raises(TimeoutError):  # the router's ACL drops a query on another game's control key
            stop_session(intruder, reply.session_id, owner="game-1", timeout_s=1.5)
        final = stop_session(game, reply.session_id, owner="game-1")
        assert final.state == "finished" and final.counted == 1 and final.frames == len(frames)
        stop_session(game, other.session_id, owner="game-1")
    assert workers.terminate() == 0
