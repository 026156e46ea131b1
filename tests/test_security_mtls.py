"""A secure deployment over real Zenoh sessions: mTLS with certificates made by openssl, the ACL of each role.

`kinescore certs`' library (make_deployment) writes a CA, certificates and configs; the service runs
on a router opened with the deployment's service.json5; every client opens Zenoh with its own
clients/NAME.json5. What must hold: a game starts and reads its own sessions and cannot stop, read
or forge another's; a sensor publishes its own key only; a therapist reads its patients' summaries
only; a client without a certificate of the CA is refused.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from kinescore import messages as msg
from kinescore.transport import free_port, keys, open_session, zenoh_config
from kinescore.transport.client import ControlRefused, Inbox, query_json, session_summaries, start_session, stop_session
from kinescore.transport.deployment import SERVICE_CONFIG, Client, Deployment, make_deployment
from kinescore.transport.sensor import publish_frames, scripted_frames, sensor_publisher
from kinescore.transport.service import Service

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="making certificates needs openssl")
DENIED_TIMEOUT_S = 1.5  # a query the ACL drops gets no reply: wait this long for none


@pytest.fixture(scope="module")
def deployment_dir(tmp_path_factory) -> Path:
    deployment = Deployment(
        clients=(
            Client("game-1", "game", sensors=("kinect-1",)),
            Client("game-2", "game", sensors=("kinect-2",)),
            Client("kinect-1", "sensor"),
            Client("kinect-2", "sensor"),
            Client("dr-a", "therapist", owners=("game-1",)),
            Client("ops", "admin"),
        ),
        port=free_port(),
    )
    return make_deployment(tmp_path_factory.mktemp("deployment"), deployment)


@pytest.fixture(scope="module")
def service(deployment_dir: Path, tmp_path_factory) -> Iterator[Service]:
    from kinescore.transport.deployment import load_deployment

    zsession = open_session(zenoh_config(None, config_file=deployment_dir / SERVICE_CONFIG))
    service = Service(
        zsession, log_path=tmp_path_factory.mktemp("log") / "sessions.jsonl", deployment=load_deployment(deployment_dir)
    )
    yield service
    service.close()
    zsession.close()


def client(deployment_dir: Path, name: str) -> zenoh.Session:
    return open_session(zenoh_config(None, config_file=deployment_dir / "clients" / f"{name}.json5"))


@pytest.fixture(scope="module")
def clients(deployment_dir: Path, service: Service) -> Iterator[dict[str, zenoh.Session]]:
    sessions = {name: client(deployment_dir, name) for name in ("game-1", "game-2", "kinect-1", "dr-a", "ops")}
    yield sessions
    for zsession in sessions.values():
        zsession.close()


def test_certificates_are_signed_by_the_ca_with_the_names_as_common_names(deployment_dir: Path) -> None:
    for pem in [deployment_dir / "kinescore-service.pem", *sorted((deployment_dir / "clients").glob("*.pem"))]:
        done = subprocess.run(
            ["openssl", "verify", "-CAfile", str(deployment_dir / "ca.pem"), str(pem)], capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr
        subject = subprocess.run(
            ["openssl", "x509", "-noout", "-subject", "-in", str(pem)], capture_output=True, text=True, check=True
        ).stdout
        assert subject.strip().endswith(f"CN = {pem.stem}"), subject
    assert oct((deployment_dir / "ca.key").stat().st_mode)[-3:] == "600"
    config = json.loads((deployment_dir / SERVICE_CONFIG).read_text())
    assert config["access_control"]["default_permission"] == "deny"
    assert config["transport"]["link"]["tls"]["enable_mtls"] is True


def test_a_game_starts_and_reads_its_own_session(clients: dict[str, zenoh.Session], service: Service) -> None:
    game = clients["game-1"]
    reply = start_session(game, owner="game-1", sensor_id="kinect-1", exercise="deep_squat")
    assert reply.session_id.startswith("game-1.")
    reps = Inbox(game, keys.SESSION_REP.format(session_id=reply.session_id))
    frames = scripted_frames("deep_squat", reps=1, seed=4)
    publish_frames(sensor_publisher(clients["kinect-1"], "kinect-1"), frames, rate_hz=300)
    assert reps.wait_for(1, 20.0), "the game received no repetition of its own session"
    deadline = time.monotonic() + 10.0
    while session_summaries(game, reply.session_id)[0].frames < len(frames) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert session_summaries(game, reply.session_id)[0].frames == len(frames)
    final = stop_session(game, reply.session_id, owner="game-1")
    assert final.state == "finished" and final.counted == 1


def test_a_game_cannot_stop_read_or_forge_another_games_session(
    clients: dict[str, zenoh.Session], service: Service
) -> None:
    mine = start_session(clients["game-1"], owner="game-1", sensor_id="kinect-1", exercise="deep_squat").session_id
    intruder = clients["game-2"]
    # Its own control key names the other's session: unknown to it (it cannot even learn the id exists).
    with pytest.raises(ControlRefused, match="unknown_session"):
        stop_session(intruder, mine, owner="game-2")
    # The other's control key and the other's summary: the ACL drops the query, so no reply at all.
    with pytest.raises(TimeoutError):
        stop_session(intruder, mine, owner="game-1", timeout_s=DENIED_TIMEOUT_S)
    assert query_json(intruder, keys.SESSION_SUMMARY.format(session_id=mine), timeout_s=DENIED_TIMEOUT_S) == []
    assert query_json(intruder, keys.ALL_SUMMARIES, timeout_s=DENIED_TIMEOUT_S) == []
    # Its subscription to every session's results receives none of the other's.
    spy = Inbox(intruder, keys.ALL_STATUS)
    victim_reps = Inbox(clients["game-1"], keys.SESSION_REP.format(session_id=mine))
    forged = {"schema": 1, "session_id": mine, "index": 99}
    for _ in range(5):
        intruder.put(keys.SESSION_REP.format(session_id=mine), json.dumps(forged).encode())
        intruder.put(keys.sensor_key("kinect-1"), b"{}")  # nor may it pose as the sensor
        time.sleep(0.05)
    time.sleep(1.5)  # a status heartbeat a second: the spy would have one by now
    assert spy.items == []
    assert victim_reps.items == []
    assert session_summaries(clients["game-1"], mine)[0].frames == 0
    assert mine in service.sessions()
    # Nor may a game start sessions on a sensor that is not its own, or name an id outside its prefix.
    with pytest.raises(ControlRefused, match="forbidden"):
        start_session(intruder, owner="game-2", sensor_id="kinect-1", exercise="deep_squat")
    with pytest.raises(ControlRefused, match="must start with 'game-2.'"):
        start_session(intruder, owner="game-2", sensor_id="kinect-2", exercise="deep_squat", session_id="game-1.x")
    stop_session(clients["game-1"], mine, owner="game-1")


def test_a_sensor_publishes_only_its_own_key_and_controls_nothing(clients: dict[str, zenoh.Session]) -> None:
    sensor = clients["kinect-1"]
    with pytest.raises(TimeoutError):
        start_session(sensor, owner="kinect-1", sensor_id="kinect-1", exercise="deep_squat", timeout_s=DENIED_TIMEOUT_S)
    game2 = start_session(clients["game-2"], owner="game-2", sensor_id="kinect-2", exercise="deep_squat").session_id
    publish_frames(sensor_publisher(sensor, "kinect-2"), scripted_frames("deep_squat", reps=1, seed=4)[:30], 300)
    time.sleep(0.5)
    assert session_summaries(clients["game-2"], game2)[0].frames == 0
    stop_session(clients["game-2"], game2, owner="game-2")


def test_a_therapist_reads_its_patients_summaries_only(clients: dict[str, zenoh.Session]) -> None:
    own = start_session(clients["game-1"], owner="game-1", sensor_id="kinect-1", exercise="deep_squat").session_id
    other = start_session(clients["game-2"], owner="game-2", sensor_id="kinect-2", exercise="deep_squat").session_id
    therapist = clients["dr-a"]
    assert [s.session_id for s in session_summaries(therapist, own)] == [own]
    assert session_summaries(therapist, other, timeout_s=DENIED_TIMEOUT_S) == []
    with pytest.raises(TimeoutError):
        stop_session(therapist, own, owner="dr-a", timeout_s=DENIED_TIMEOUT_S)
    # The admin reaches everything through the owner-less keys.
    admin = clients["ops"]
    assert {s.session_id for s in session_summaries(admin)} >= {own, other}
    assert stop_session(admin, own).state == "finished"
    assert stop_session(admin, other).state == "finished"


@pytest.mark.parametrize("how", ["plain tcp", "tls without a certificate", "a certificate of another CA"])
def test_a_client_without_a_certificate_of_the_ca_is_refused(
    how: str, deployment_dir: Path, service: Service, tmp_path: Path
) -> None:
    port = json.loads((deployment_dir / "deployment.json").read_text())["port"]
    config: dict = {"mode": "client", "connect": {"endpoints": [f"tls/127.0.0.1:{port}"]}}
    config["scouting"] = {"multicast": {"enabled": False}}
    tls = {"root_ca_certificate": str(deployment_dir / "ca.pem")}
    if how == "plain tcp":
        config["connect"]["endpoints"] = [f"tcp/127.0.0.1:{port}"]
    elif how == "a certificate of another CA":
        stranger = make_deployment(tmp_path / "other", Deployment(clients=(Client("game-1", "game", ("kinect-1",)),)))
        tls.update(
            connect_private_key=str(stranger / "clients" / "game-1.key"),
            connect_certificate=str(stranger / "clients" / "game-1.pem"),
            enable_mtls=True,
        )
    config["transport"] = {"link": {"tls": tls}}
    with pytest.raises(zenoh.ZError, match="Unable to connect"):
        zenoh.open(zenoh.Config.from_json5(json.dumps(config)))


def test_serve_secure_refuses_an_open_config_and_exposure_needs_a_flag(deployment_dir: Path, tmp_path: Path) -> None:
    def serve(*args: str) -> subprocess.CompletedProcess:
        command = [sys.executable, "-m", "kinescore", "serve", "--no-log", *args]
        return subprocess.run(command, capture_output=True, text=True, timeout=60)

    done = serve("--listen", f"tcp/0.0.0.0:{free_port()}")
    assert done.returncode == 2 and "--expose" in done.stderr and "--secure" in done.stderr
    done = serve("--scouting")
    assert done.returncode == 2 and "multicast scouting" in done.stderr
    broken = tmp_path / "broken"
    shutil.copytree(deployment_dir, broken)
    config = json.loads((broken / SERVICE_CONFIG).read_text())
    config["access_control"]["enabled"] = False
    (broken / SERVICE_CONFIG).write_text(json.dumps(config))
    done = serve("--secure", str(broken))
    assert done.returncode == 2 and "access_control and mTLS" in done.stderr


def test_certs_command_writes_a_deployment(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "kinescore", "certs", str(tmp_path / "d"), "--game", "g1:k1,k2", "--sensor", "k1"]
    done = subprocess.run(command + ["--therapist", "dr:g1", "--admin", "ops"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    data = json.loads((tmp_path / "d" / "deployment.json").read_text())
    assert [(c["name"], c["role"]) for c in data["clients"]] == [
        ("g1", "game"), ("k1", "sensor"), ("dr", "therapist"), ("ops", "admin")
    ]  # fmt: skip
    assert data["clients"][0]["sensors"] == ["k1", "k2"]
    for name in ("g1", "k1", "dr", "ops"):
        assert (tmp_path / "d" / "clients" / f"{name}.json5").is_file()
    bad = subprocess.run(command[:5] + ["--game", "g.1:k1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "not a valid name" in bad.stderr
    assert msg.ErrorMessage(code="forbidden", error="x").code == "forbidden"
