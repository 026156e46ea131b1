"""The service over real Zenoh sessions on loopback, in-process: control, errors, liveliness, queries.

Every test has its own free port and explicit endpoints, multicast scouting off.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import zenoh

import kinescore
from kinescore import messages as msg
from kinescore.cli import build_parser
from kinescore.cli import main as cli_main
from kinescore.transport import keys, loopback_endpoint, open_session, zenoh_config
from kinescore.transport.client import ControlRefused, Inbox, query_json, session_summaries, start_session, stop_session
from kinescore.transport.frames import FrameThreads
from kinescore.transport.limits import Limits
from kinescore.transport.sensor import publish_frames, scripted_frames, sensor_publisher
from kinescore.transport.service import Service
from kinescore.transport.workers import worker_command


def wait_until(condition: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return condition()


@pytest.fixture(scope="module")
def squat_frames() -> list:
    return scripted_frames("deep_squat", reps=2, seed=3)


@pytest.fixture()
def endpoint() -> str:
    return loopback_endpoint()


@pytest.fixture()
def service(endpoint: str, tmp_path) -> Iterator[Service]:
    zsession = open_session(zenoh_config("peer", listen=[endpoint]))
    service = Service(zsession, log_path=tmp_path / "sessions.jsonl")
    yield service
    service.close()
    zsession.close()


@pytest.fixture()
def client(endpoint: str, service: Service) -> Iterator[zenoh.Session]:
    zsession = open_session(zenoh_config("peer", connect=[endpoint]))
    yield zsession
    zsession.close()


def test_config_builder_rejects_bad_input(tmp_path) -> None:
    with pytest.raises(ValueError, match="mode 'server'"):
        zenoh_config("server")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="PROTOCOL/ADDRESS"):
        zenoh_config("peer", listen=["127.0.0.1:7447"])
    with pytest.raises(ValueError, match="does not exist"):
        zenoh_config(config_file=tmp_path / "missing.json5")
    config_file = tmp_path / "zenoh.json5"
    config_file.write_text('{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:1"] } }')
    config = zenoh_config("peer", listen=["tcp/127.0.0.1:2"], config_file=config_file)
    assert json.loads(config.get_json("mode")) == "peer"  # the command line wins over the file
    assert json.loads(config.get_json("connect/endpoints")) == ["tcp/127.0.0.1:1"]
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False
    assert json.loads(zenoh_config(None, config_file=config_file).get_json("mode")) == "client"  # the file's


def test_start_stop_and_liveliness(client: zenoh.Session, service: Service, tmp_path) -> None:
    seen: list[tuple[str, str]] = []
    client.liveliness().declare_subscriber(
        keys.ALL_SESSIONS_LIVELINESS, lambda s: seen.append((str(s.kind), str(s.key_expr)))
    )
    status = Inbox(client, keys.ALL_STATUS)
    reply = start_session(client, sensor_id="kinect-1", exercise="deep_squat", set={"reps": 3}, session_id="s-one")
    assert reply.session_id == "s-one" and reply.sensor_id == "kinect-1"
    token_key = keys.SESSION_LIVELINESS.format(session_id="s-one")
    assert wait_until(lambda: ("SampleKind.PUT", token_key) in seen)
    alive = [str(r.ok.key_expr) for r in client.liveliness().get(keys.ALL_SESSIONS_LIVELINESS, timeout=2) if r.ok]
    assert alive == [token_key]
    assert wait_until(lambda: status.items and status.items[-1]["state"] == "waiting")
    assert status.items[-1]["reps_target"] == 3  # the "set" override reached the profile

    summary = stop_session(client, "s-one")
    assert summary.session_id == "s-one" and summary.state == "finished" and summary.frames == 0
    assert wait_until(lambda: ("SampleKind.DELETE", token_key) in seen)
    assert wait_until(lambda: status.items[-1]["state"] == "finished")
    logged = [json.loads(line) for line in (tmp_path / "sessions.jsonl").read_text().splitlines()]
    assert [entry["session_id"] for entry in logged] == ["s-one"]
    # A finished session still answers its summary; stopping it again returns the same summary.
    assert [s.session_id for s in session_summaries(client, "s-one")] == ["s-one"]
    assert stop_session(client, "s-one").model_dump() == summary.model_dump()
    assert service.sessions() == []


@pytest.mark.parametrize(
    ("request_body", "code", "words"),
    [
        ({"sensor_id": "k", "exercise": "deep_sqat"}, "unknown_exercise", ["deep_sqat", "did you mean 'deep_squat'"]),
        ({"sensor_id": "k", "exercize": "deep_squat"}, "bad_request", ["exercise: Field required", "exercize"]),
        ({"sensor_id": "k/1", "exercise": "deep_squat"}, "bad_request", ["sensor_id 'k/1' is not a valid id"]),
        ({"sensor_id": "k", "exercise": "deep_squat", "set": {"reps": -2}}, "bad_profile", ["reps"]),
        ({"sensor_id": "k", "exercise": "deep_squat", "height_m": 18}, "bad_request", ["height_m"]),
        (
            {"sensor_id": "k", "exercise": "deep_squat", "set": {"tuning_profile": "/etc/x.json"}},
            "bad_request",
            ["names a file"],
        ),
        ({"sensor_id": "k", "exercise": "../exercises/deep_squat.yaml"}, "unknown_exercise", ["on offer: arm_raise"]),
    ],
)
def test_bad_start_request_says_why(client: zenoh.Session, request_body: dict, code: str, words: list[str]) -> None:
    with pytest.raises(ControlRefused) as refused:
        start_session(client, **request_body)
    assert refused.value.message.code == code
    for word in words:
        assert word in refused.value.message.error
    for server_path in (str(Path(kinescore.__file__).parent), str(Path.home())):  # never where the service runs
        assert server_path not in refused.value.message.error


def test_error_reply_is_json_and_duplicate_ids_are_refused(client: zenoh.Session) -> None:
    replies = query_json(client, keys.CONTROL_START, None)
    assert replies == [(False, {"schema": 1, "code": "bad_request", "error": replies[0][1]["error"]})]
    assert "needs a JSON payload" in replies[0][1]["error"]
    start_session(client, sensor_id="k", exercise="arm_raise", session_id="dup")
    with pytest.raises(ControlRefused, match="session_exists"):
        start_session(client, sensor_id="k", exercise="arm_raise", session_id="dup")
    with pytest.raises(ControlRefused, match="unknown_session"):
        stop_session(client, "nobody")


def test_profiles_query_lists_builtin_exercises(client: zenoh.Session) -> None:
    ((ok, body),) = query_json(client, keys.PROFILES)
    profiles = msg.ProfilesMessage.model_validate(body).profiles
    ids = [p.id for p in profiles]
    assert "deep_squat" in ids and "shoulder_abduction" in ids
    squat = profiles[ids.index("deep_squat")]
    assert squat.description and "knee_angle_r" in squat.target_rom


def test_bad_frames_are_reported_and_the_session_goes_on(
    client: zenoh.Session, service: Service, squat_frames: list
) -> None:
    events = Inbox(client, keys.ALL_EVENTS)
    frames_out = Inbox(client, keys.ALL_FRAMES)
    reply = start_session(client, sensor_id="kinect-2", exercise="deep_squat")
    publisher = sensor_publisher(client, "kinect-2")
    good = [msg.encode_sensor_frame(f) for f in squat_frames[:20]]
    bad = [
        b"{not json",
        b'{"t": 0.5, "joints": {"SpineBase": [0, 0, "x"]}}',
        json.dumps({"t": 1e9, "joint": {}}).encode(),
    ]
    for payload in good[:10] + bad + good[10:]:
        publisher.put(payload)
    assert wait_until(lambda: len(frames_out.items) >= 20)
    rejected = [e["event"] for e in events.items if e["event"]["type"] == "frame_rejected"]
    reasons = [r["reason"] for r in rejected]
    assert len(rejected) == 3, reasons
    assert "not valid JSON" in reasons[0]
    assert "joints.SpineBase[2]" in reasons[1]
    assert "unknown frame field 'joint'" in reasons[2]
    assert all(r["sensor_id"] == "kinect-2" for r in rejected)
    results = [msg.FrameMessage.model_validate(f) for f in frames_out.items]
    assert all(r.session_id == reply.session_id for r in results)
    assert [r.t for r in results] == pytest.approx([f.t for f in squat_frames[:20]])
    final = service.stop_session(reply.session_id)
    assert final.frames == 20
    assert final.errors == 3  # the frames the service refused before the Session count as errors too


def test_session_survives_client_disconnect(endpoint: str, service: Service, squat_frames: list) -> None:
    with open_session(zenoh_config("peer", connect=[endpoint])) as game:
        reply = start_session(game, sensor_id="kinect-3", exercise="deep_squat")
    with open_session(zenoh_config("peer", connect=[endpoint])) as sensor:
        publish_frames(sensor_publisher(sensor, "kinect-3"), squat_frames[:60], rate_hz=600)
        assert wait_until(lambda: session_summaries(sensor, reply.session_id)[0].frames == 60)
    with open_session(zenoh_config("peer", connect=[endpoint])) as game_again:
        (summary,) = session_summaries(game_again, reply.session_id)
        assert summary.state == "running" and summary.frames == 60
        assert reply.session_id in service.sessions()


def test_frame_rate_limits_frame_results(endpoint: str, tmp_path, squat_frames: list) -> None:
    with (
        open_session(zenoh_config("peer", listen=[endpoint])) as zs,
        open_session(zenoh_config("peer", connect=[endpoint])) as game,
    ):
        service = Service(zs, frame_rate_hz=10.0, log_path=None)
        frames_out = Inbox(game, keys.ALL_FRAMES)
        reply = start_session(game, sensor_id="k", exercise="deep_squat")
        publish_frames(sensor_publisher(game, "k"), squat_frames[:60], rate_hz=60)  # 1 s of frames
        assert wait_until(lambda: session_summaries(game, reply.session_id)[0].frames == 60)
        service.close()
        assert 8 <= len(frames_out.items) <= 13


def test_sessions_get_the_frames_of_their_own_sensor(
    client: zenoh.Session, service: Service, squat_frames: list
) -> None:
    frames_out = Inbox(client, keys.ALL_FRAMES)
    a1 = start_session(client, sensor_id="kinect-a", exercise="deep_squat").session_id
    a2 = start_session(client, sensor_id="kinect-a", exercise="sit_to_stand").session_id
    b = start_session(client, sensor_id="kinect-b", exercise="deep_squat").session_id
    publish_a = threading.Thread(
        target=publish_frames, args=(sensor_publisher(client, "kinect-a"), squat_frames[:50], 300)
    )
    publish_a.start()
    publish_frames(sensor_publisher(client, "kinect-b"), squat_frames[:30], rate_hz=300)
    publish_a.join()
    assert wait_until(lambda: len(frames_out.items) >= 130)
    time.sleep(0.1)
    per_session = {sid: [f["t"] for f in frames_out.items if f["session_id"] == sid] for sid in (a1, a2, b)}
    assert per_session[a1] == per_session[a2] == [f.t for f in squat_frames[:50]]
    assert per_session[b] == [f.t for f in squat_frames[:30]]
    assert len(frames_out.items) == 130
    assert {s.session_id: s.exercise for s in session_summaries(client)} == {
        a1: "deep_squat",
        a2: "sit_to_stand",
        b: "deep_squat",
    }


def test_completed_set_finishes_the_session(
    client: zenoh.Session, service: Service, squat_frames: list, tmp_path
) -> None:
    summaries, events = Inbox(client, keys.ALL_SUMMARIES), Inbox(client, keys.ALL_EVENTS)
    gone: list[str] = []
    client.liveliness().declare_subscriber(
        keys.ALL_SESSIONS_LIVELINESS,
        lambda s: gone.append(str(s.key_expr)) if str(s.kind) == "SampleKind.DELETE" else None,
    )
    reply = start_session(client, sensor_id="kinect-4", exercise="deep_squat", set={"reps": 1})
    publish_frames(sensor_publisher(client, "kinect-4"), squat_frames, rate_hz=600)  # two scripted repetitions
    assert summaries.wait_for(1, 10.0)
    (final,) = [msg.SummaryMessage.model_validate(s) for s in summaries.items]
    assert final.session_id == reply.session_id and final.state == "finished" and final.counted == 1
    assert final.frames < len(squat_frames)  # the frames after the set completed were not used
    assert any(e["event"]["type"] == "set_completed" for e in events.items)
    assert wait_until(lambda: gone == [keys.SESSION_LIVELINESS.format(session_id=reply.session_id)])
    assert service.sessions() == []
    (logged,) = (tmp_path / "sessions.jsonl").read_text().splitlines()
    assert json.loads(logged)["session_id"] == reply.session_id


def test_an_idle_service_sleeps_after_its_poll(client: zenoh.Session, service: Service, squat_frames: list) -> None:
    # The frame thread polls its channel for POLL_S after a frame, then blocks: with no frames coming,
    # the whole process (Zenoh's threads included) must use next to no CPU.
    frames_out = Inbox(client, keys.ALL_FRAMES)
    start_session(client, sensor_id="kinect-idle", exercise="deep_squat")
    publish_frames(sensor_publisher(client, "kinect-idle"), squat_frames[:10], rate_hz=300)
    assert wait_until(lambda: len(frames_out.items) == 10)
    time.sleep(0.1)
    cpu_before, wall_before = time.process_time(), time.monotonic()
    time.sleep(1.0)
    cpu_share = (time.process_time() - cpu_before) / (time.monotonic() - wall_before)
    assert cpu_share < 0.2, f"an idle service used {cpu_share:.0%} of a CPU"


def test_two_frame_threads_keep_each_sessions_frames_in_order(endpoint: str, squat_frames: list) -> None:
    # `kinescore serve --threads 2`: each sensor's sessions run on one of the threads, every frame once.
    with (
        open_session(zenoh_config("peer", listen=[endpoint])) as zs,
        open_session(zenoh_config("peer", connect=[endpoint])) as game,
    ):
        with pytest.raises(ValueError, match="frame_threads"):
            Service(zs, frame_threads=0)
        service = Service(zs, log_path=None, frame_threads=2)
        frames_out = Inbox(game, keys.ALL_FRAMES)
        ids = {sensor: start_session(game, sensor_id=sensor, exercise="deep_squat").session_id for sensor in "abc"}
        threads = [
            threading.Thread(target=publish_frames, args=(sensor_publisher(game, sensor), squat_frames[:40], 300))
            for sensor in ids
        ]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert wait_until(lambda: len(frames_out.items) >= 120)
        time.sleep(0.1)
        service.close()
    for session_id in ids.values():
        assert [f["t"] for f in frames_out.items if f["session_id"] == session_id] == [f.t for f in squat_frames[:40]]
    assert len(frames_out.items) == 120


def _service(endpoint: str, log_path, **limits) -> tuple[zenoh.Session, Service]:
    zsession = open_session(zenoh_config("peer", listen=[endpoint]))
    return zsession, Service(zsession, log_path=log_path, limits=Limits(**limits) if limits else None)


def test_a_wildcard_control_query_starts_nothing(client: zenoh.Session, service: Service) -> None:
    request = {"sensor_id": "k", "exercise": "deep_squat"}
    replies = query_json(client, "kinescore/control/*", request)
    assert replies and all(not ok and body["code"] == "bad_request" for ok, body in replies)
    assert "no wildcard" in replies[0][1]["error"]
    assert query_json(client, "kinescore/control/**", request) and service.sessions() == []


def test_limits_per_service_and_per_client_refuse_with_a_clear_error(endpoint: str) -> None:
    zs, service = _service(endpoint, None, max_sessions=3, max_sessions_per_client=2)
    try:
        with open_session(zenoh_config("peer", connect=[endpoint])) as game:
            for owner in ("a", "a"):
                start_session(game, owner=owner, sensor_id="k", exercise="arm_raise")
            with pytest.raises(ControlRefused, match="limit_reached: client 'a' runs 2 sessions"):
                start_session(game, owner="a", sensor_id="k", exercise="arm_raise")
            start_session(game, owner="b", sensor_id="k", exercise="arm_raise")
            with pytest.raises(ControlRefused, match="limit_reached: the service runs 3 sessions"):
                start_session(game, owner="c", sensor_id="k", exercise="arm_raise")
            # An owner stops only its own sessions; the owner-less key (an admin's) stops any.
            theirs = next(i for i in service.sessions() if i.startswith("b."))
            with pytest.raises(ControlRefused, match="unknown_session"):
                stop_session(game, theirs, owner="a")
            assert stop_session(game, theirs).state == "finished"
            start_session(game, owner="c", sensor_id="k", exercise="arm_raise")  # room again
    finally:
        service.close()
        zs.close()


def test_an_idle_session_is_finished_and_logged(endpoint: str, tmp_path, squat_frames: list) -> None:
    zs, service = _service(endpoint, tmp_path / "sessions.jsonl", idle_timeout_s=0.6)
    try:
        with open_session(zenoh_config("peer", connect=[endpoint])) as game:
            fed = start_session(game, sensor_id="k-fed", exercise="deep_squat").session_id
            idle = start_session(game, sensor_id="k-idle", exercise="deep_squat").session_id
            publisher = sensor_publisher(game, "k-fed")
            for frame in squat_frames[:40]:  # 1.3 s of frames at 30 Hz: the fed one never goes idle
                publisher.put(msg.encode_sensor_frame(frame))
                time.sleep(1 / 30)
            assert service.sessions() == [fed]
            assert wait_until(lambda: service.sessions() == [], timeout_s=3.0)
        logged = {e["session_id"]: e for e in map(json.loads, (tmp_path / "sessions.jsonl").read_text().splitlines())}
        assert logged[idle]["ended"] == "idle" and logged[idle]["frames"] == 0
        assert logged[fed]["ended"] == "idle" and logged[fed]["frames"] == 40
    finally:
        service.close()
        zs.close()


def test_a_flooding_sensor_is_cut_to_its_rate_and_the_drops_counted(endpoint: str, tmp_path, squat_frames) -> None:
    zs, service = _service(endpoint, tmp_path / "sessions.jsonl", max_frame_rate_hz=50.0)
    try:
        with open_session(zenoh_config("peer", connect=[endpoint])) as game:
            session_id = start_session(game, sensor_id="flood", exercise="deep_squat").session_id
            started = time.monotonic()
            publish_frames(sensor_publisher(game, "flood"), squat_frames[:160], rate_hz=400)  # 0.4 s

            def taken() -> int:  # frames the service has run or dropped (it drops them as it takes them out)
                (summary,) = session_summaries(game, session_id)
                return summary.frames + summary.errors

            assert wait_until(lambda: taken() == 160, 20.0)
            elapsed = time.monotonic() - started  # the bucket refills on the service's clock, as it takes frames
            summary = stop_session(game, session_id)
        allowed = 50 + 50 * elapsed  # a second's burst, then the rate
        assert 50 <= summary.frames <= allowed, (summary.frames, elapsed)
        logged = json.loads((tmp_path / "sessions.jsonl").read_text().splitlines()[-1])
        assert logged["frames_dropped"] == 160 - summary.frames
        assert summary.errors == logged["frames_dropped"]  # skipped frames: counted in errors
    finally:
        service.close()
        zs.close()


def test_restart_rebuilds_the_index_never_reuses_ids_and_records_cut_off_sessions(
    endpoint: str, tmp_path, squat_frames: list
) -> None:
    log_path = tmp_path / "sessions.jsonl"
    zs, service = _service(endpoint, log_path)
    with open_session(zenoh_config("peer", connect=[endpoint])) as game:
        start_session(game, sensor_id="k1", exercise="deep_squat", session_id="done-1")
        stop_session(game, "done-1")
        start_session(game, sensor_id="k2", exercise="deep_squat", session_id="cut-1")
        reps = Inbox(game, keys.ALL_REPS)
        publish_frames(sensor_publisher(game, "k2"), squat_frames, rate_hz=600)
        assert reps.wait_for(2, 20.0)
    checkpoints = [json.loads(line) for line in log_path.with_name("sessions.running.jsonl").read_text().splitlines()]
    assert [c["counted"] for c in checkpoints if c["session_id"] == "cut-1"][-1] == 2
    # A crash: the service ends without finishing cut-1 (its frame threads and Zenoh are simply dropped).
    service._closed = True
    zs.close()
    zs, service = _service(endpoint, log_path)
    try:
        with open_session(zenoh_config("peer", connect=[endpoint])) as game:
            (done,) = session_summaries(game, "done-1")
            (cut,) = session_summaries(game, "cut-1")
            assert done.state == "finished" and cut.state == "finished" and cut.counted == 2
            for used in ("done-1", "cut-1"):
                with pytest.raises(ControlRefused, match="session_exists: .* never given twice"):
                    start_session(game, sensor_id="k1", exercise="deep_squat", session_id=used)
        logged = [json.loads(line) for line in log_path.read_text().splitlines()]
        assert [(e["session_id"], e["ended"]) for e in logged] == [("done-1", "stopped"), ("cut-1", "interrupted")]
        assert log_path.with_name("sessions.running.jsonl").read_text() == ""
    finally:
        service.close()
        zs.close()


def test_a_slow_reader_loses_results_and_is_told_how_many(endpoint: str) -> None:
    """Results go out with congestion control DROP (a reader that blocks cannot hold up the service); Zenoh's
    sample-miss detection on the session's publishers tells that reader how many it lost (issue 15: drops
    counted per subscriber), while a reader that keeps up beside it loses none."""
    import zenoh.ext

    frames = scripted_frames("deep_squat", reps=40, seed=4)  # ~7 MB of results: more than loopback buffers hold
    stalled, after = frames[:-5], frames[-5:]

    def long_lease(config: zenoh.Config) -> zenoh.Config:
        # The stalled reader hears nothing from the service while its callback blocks; with Zenoh's 10 s
        # lease its link expired when a loaded machine took longer than that over the frames, and the
        # reconnected link told it of no loss (seen: 263 received, 0 missed). The stall is the test's, not
        # a link failure: the leases outlast it.
        config.insert_json5("transport/link/tx/lease", "120000")
        return config

    with (
        open_session(long_lease(zenoh_config("peer", listen=[endpoint]))) as zs,
        open_session(long_lease(zenoh_config("peer", connect=[endpoint]))) as slow,
        open_session(long_lease(zenoh_config("peer", connect=[endpoint]))) as game,
    ):
        service = Service(zs, log_path=None)  # a frame result for every frame
        reply = start_session(game, sensor_id="k", exercise="deep_squat", set={"reps": 100})
        key = keys.session_key(keys.SESSION_FRAME, reply.session_id)
        got, missed = [0], [0]
        resume = threading.Event()

        def on_frame(_sample: zenoh.Sample) -> None:
            got[0] += 1
            if got[0] == 1:  # a game that stalls until every result is out: its link fills, Zenoh drops
                resume.wait(120)

        def on_miss(miss: zenoh.ext.Miss) -> None:
            missed[0] += miss.nb

        reader = zenoh.ext.declare_advanced_subscriber(
            slow, key, on_frame, recovery=zenoh.ext.RecoveryConfig(heartbeat=True)
        )
        listener = reader.sample_miss_listener(on_miss)
        keeps_up = Inbox(game, key)
        time.sleep(0.3)
        sensor = sensor_publisher(game, "k")
        publish_frames(sensor, stalled, rate_hz=2000)
        # One frame result per frame (no frame rate set), every one to the reader that keeps up. On a loaded
        # machine the service takes its time over them: wait while they keep coming, not for a fixed time.
        assert wait_while_growing(lambda: len(keeps_up.items), len(stalled)), (len(keeps_up.items), len(stalled))
        time.sleep(0.5)
        resume.set()
        # Let the reader take what its link still holds before the session goes on: results put while that
        # backlog drains are dropped too, and when all of `after`'s were (seen under load: 3185 received, 1
        # missed of 5043), nothing later shows the reader the gap.
        sent = len(frames)
        wait_while_growing(lambda: got[0], sent, idle_s=1.0, limit_s=60.0)
        # The session goes on, as a live one does: the next results show the reader the gap in the sequence.
        # (The sporadic heartbeat after the last result cannot be relied on here: it went out while this
        # reader's link was full, and was dropped with the results; nothing then repeats it.)
        publish_frames(sensor, after, rate_hz=30)
        assert wait_until(lambda: got[0] + missed[0] == sent, 20), (got[0], missed[0], sent)
        assert missed[0] > 0
        assert wait_until(lambda: len(keeps_up.items) == sent, 10), (len(keeps_up.items), sent)  # it lost none
        print(f"slow reader: {got[0]} received, {missed[0]} missed and counted, of {sent}")
        listener.undeclare()
        reader.undeclare()
        service.close()


def wait_while_growing(count: Callable[[], int], target: int, idle_s: float = 15.0, limit_s: float = 180.0) -> bool:
    """Wait until count() reaches target, for as long as it keeps growing (at most idle_s without growth)."""
    deadline, last, last_change = time.monotonic() + limit_s, -1, time.monotonic()
    while time.monotonic() < deadline:
        now_count = count()
        if now_count >= target:
            return True
        if now_count != last:
            last, last_change = now_count, time.monotonic()
        elif time.monotonic() - last_change > idle_s:
            return False
        time.sleep(0.05)
    return count() >= target


def test_a_service_that_does_not_poll_after_a_frame_still_takes_every_frame(endpoint: str, squat_frames: list) -> None:
    # poll_s=0: the frame thread sleeps between frames (serve --poll-ms 0); none is lost or left queued.
    with (
        open_session(zenoh_config("peer", listen=[endpoint])) as zs,
        open_session(zenoh_config("peer", connect=[endpoint])) as game,
    ):
        service = Service(zs, log_path=None, poll_s=0.0)
        try:
            reply = start_session(game, sensor_id="k-nopoll", exercise="deep_squat")
            publish_frames(sensor_publisher(game, "k-nopoll"), squat_frames[:45], rate_hz=30)
            assert wait_until(lambda: session_summaries(game, reply.session_id)[0].frames == 45)
        finally:
            service.close()
        with pytest.raises(ValueError, match="poll after a frame"):
            FrameThreads(zs, 1, lambda sensor, payload: None, poll_s=-1.0)
    parser = build_parser(["serve"])
    command = worker_command(parser.parse_args(["serve", "--poll-ms", "0.5"]), "w-1", ["tcp/127.0.0.1:7447"], None)
    assert command[command.index("--poll-ms") + 1] == "0.5"  # the workers of `serve --workers` poll as told
    # A bad number is refused before any worker starts: one error, from the launcher.
    assert cli_main(["serve", "--workers", "2", "--poll-ms", "-1"]) == 2


def test_sensors_removed_while_their_frames_are_read_leave_the_frame_thread_running(endpoint: str) -> None:
    # A sensor's last session ending (a control thread) while the frame thread reads that sensor's frames:
    # undeclared from the control thread, the subscription once raised "Already mutably borrowed" in the
    # frame thread's try_recv and ended it, and with it every session's frames (the stuck-reader test).
    got: dict[str, int] = {}
    lock = threading.Lock()

    def on_frame(sensor_id: str, payload: bytes) -> None:
        busy_until = time.perf_counter() + 0.0003  # a session's step: the sweep's snapshot of channels ages
        while time.perf_counter() < busy_until:
            pass
        with lock:
            got[sensor_id] = got.get(sensor_id, 0) + 1

    with (
        open_session(zenoh_config("peer", listen=[endpoint])) as zs,
        open_session(zenoh_config("peer", connect=[endpoint])) as sensors,
    ):
        threads = FrameThreads(zs, 1, on_frame, poll_s=0.0)
        churn = [f"churn-{i}" for i in range(4)]
        threads.add_sensor("steady")
        publishers = {name: sensor_publisher(sensors, name) for name in ["steady", *churn]}
        stop = threading.Event()

        def flood() -> None:  # every sensor's frames, as fast as they go
            while not stop.is_set():
                for publisher in publishers.values():
                    publisher.put(b"{}")

        flooder = threading.Thread(target=flood)
        flooder.start()
        try:
            for _ in range(300):  # sessions of the churn sensors start and end while their frames come
                for name in churn:
                    threads.add_sensor(name)
                time.sleep(0.001)
                for name in churn:
                    threads.remove_sensor(name)
            with lock:
                steady_before = got.get("steady", 0)
            assert wait_until(lambda: got.get("steady", 0) > steady_before + 100, timeout_s=5.0)
            assert all(thread.is_alive() for thread in threads._threads)
            assert threads.sensors == 1 and sum(got.get(name, 0) for name in churn) > 0
        finally:
            stop.set()
            flooder.join()
            threads.close(drain_s=0.5)
