"""Fuzzing live frames: every bad sensor message is refused with a reason, and nobody else notices.

Payloads come from the corpus (tests/data/fuzz/frames.jsonl: each payload with the words its reason must
say), from seeded mutants of good frames (fields given evil values from tests/data/fuzz, bytes flipped,
text cut, nesting deepened) and from hypothesis. Each goes through the service's decode path
(`decode_sensor_frame`) and, when it decodes, into a session of its own: it must raise nothing but
`RecordingError`, warn nothing, take less than a time limit, and leave the good session beside it
exact (its summary equal to the offline Session's on the same frames). Through a real service on
loopback, every bad frame gets one `frame_rejected` event. Clock jumps re-base a session's clock.
`make test` runs a fast subset; `make fuzz` (KINESCORE_FUZZ=full) runs >= 10,000 malformed frames.
"""

from __future__ import annotations

import json
import logging
import os
import random
import time
import warnings
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinescore import messages as msg
from kinescore.sensors import Frame, Recording, RecordingError
from kinescore.session import Session
from kinescore.session.offline import run_recording
from kinescore.transport import keys, loopback_endpoint, open_session, zenoh_config
from kinescore.transport.client import Inbox, start_session
from kinescore.transport.sensor import scripted_frames, sensor_publisher
from kinescore.transport.service import Service
from test_fuzz_files import Tally, time_limit

pytestmark = pytest.mark.fuzz

FUZZ = os.path.join(os.path.dirname(__file__), "data", "fuzz")
FULL = os.environ.get("KINESCORE_FUZZ") == "full"
FRAMES = 10_000 if FULL else 600
SERVICE_FRAMES = 3_000 if FULL else 150
HYPOTHESIS_EXAMPLES = 2_000 if FULL else 100
TIME_LIMIT_S = 2.0  # per frame: a live session steps in milliseconds
EXERCISE = "deep_squat"
SOURCE = "kinescore/sensor/fuzz/skeleton"
with open(os.path.join(FUZZ, "evil_values.json"), encoding="utf-8") as _file:
    EVIL_VALUES: list = json.load(_file)


@pytest.fixture(scope="module")
def good_frames() -> list[Frame]:
    return scripted_frames(EXERCISE, reps=2, seed=5)


def corpus_frames() -> list[tuple[str, str]]:
    with open(os.path.join(FUZZ, "frames.jsonl"), encoding="utf-8") as file:
        cases = [json.loads(line) for line in file if line.strip()]
    cases.append({"payload": "[" * 100_000 + "]" * 100_000, "reason": "nested too deeply"})
    return [(case["payload"], case["reason"]) for case in cases]


@pytest.mark.parametrize(("payload", "reason"), corpus_frames(), ids=[r for _, r in corpus_frames()])
def test_corpus_frame_is_rejected_with_its_reason(payload: str, reason: str) -> None:
    with pytest.raises(RecordingError, match="^kinescore/sensor/fuzz/skeleton: ") as refused:
        msg.decode_sensor_frame(payload.encode(), source=SOURCE)
    assert reason in refused.value.reason
    assert "np." not in refused.value.reason and len(refused.value.reason) < 300


def test_kinect_zero_joint_is_not_tracked() -> None:
    """docs/formats.md: (0, 0, 0) is a joint the Kinect did not deliver, in a message as in a file."""
    for spine_base in ([0.0, 0.0, 0.0], [0, 0, 0]):  # the fast path (floats) and the checked one (ints)
        payload = {"t": 0.0, "joints": {"SpineBase": spine_base, "SpineMid": [0.1, 0.2, 2.0]}}
        frame = msg.decode_sensor_frame(json.dumps(payload).encode())
        assert frame.tracking[0] == 0 and frame.tracking[1] == 2
        assert np.isnan(frame.positions[0]).all()


def mutant_payloads(template: dict, count: int, seed: int) -> Iterator[bytes]:
    """`count` malformed payloads made from a good frame object (seeded)."""
    rnd = random.Random(seed)
    joints = list(template["joints"])
    for _ in range(count):
        obj = json.loads(json.dumps(template))
        kind = rnd.randrange(9)
        value = rnd.choice(EVIL_VALUES)
        if kind == 0:
            obj["t"] = value
        elif kind == 1:
            obj["joints"][rnd.choice(joints)] = value
        elif kind == 2:
            obj["joints"][rnd.choice(joints)][rnd.randrange(3)] = value
        elif kind == 3:
            obj["tracking"][rnd.choice(joints)] = value
        elif kind == 4:
            obj[rnd.choice(["joints", "tracking", "schema", "extra", "unknown", "t"])] = value
        elif kind == 5:
            obj["joints"][rnd.choice([j.lower() for j in joints] + ["", "Spine Base"])] = [0.1, 0.2, 2.0]
        elif kind == 6:
            obj = value
        text = json.dumps(obj).encode()
        if kind == 7:  # bytes flipped
            data = bytearray(text)
            for _ in range(rnd.randint(1, 6)):
                data[rnd.randrange(len(data))] = rnd.randrange(256)
            text = bytes(data)
        elif kind == 8:  # cut, or nested deeper than any parser goes
            text = text[: rnd.randrange(len(text))] if rnd.random() < 0.8 else b'{"t": 0.0, "joints": ' + b"[" * 5000
        yield text


def push_checked(session: Session, payload: bytes, tally: Tally) -> bool:
    """Decode and push one payload under the rules; True if the session used it, False if it was refused."""
    tally.inputs += 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        started = time.perf_counter()
        try:
            with time_limit(TIME_LIMIT_S):
                try:
                    frame = msg.decode_sensor_frame(payload, source=SOURCE)
                except RecordingError as exc:
                    tally.refused += 1
                    if "np." in exc.reason or len(exc.reason) > 300:
                        tally.failures.append(f"{payload[:80]!r}: unclear reason {exc.reason[:300]!r}")
                    return False
                result = session.push(frame)
        except Exception as exc:  # a traceback a sensor could cause
            tally.failures.append(f"{payload[:80]!r}: {type(exc).__name__}: {str(exc)[:200]}")
            return False
        except BaseException as exc:  # the time limit
            tally.hangs.append(f"{payload[:80]!r}: {exc} ({time.perf_counter() - started:.1f} s)")
            return False
    if caught:
        tally.failures.append(f"{payload[:80]!r}: warning {caught[0].message}")
    if result.skipped:
        tally.refused += 1
        if not result.error or "np." in result.error:
            tally.failures.append(f"{payload[:80]!r}: skipped without a clear error: {result.error!r}")
        return False
    tally.read += 1
    return True


def summary_counts(summary) -> dict:
    return summary.model_dump(exclude={"session_id"})


def test_malformed_frames_beside_a_good_session(good_frames: list[Frame]) -> None:
    offline = run_recording(Recording(good_frames, rate_hz=30.0), EXERCISE).summary
    good, fuzzed = Session(EXERCISE), Session(EXERCISE)
    templates = [msg.frame_to_json(frame) for frame in good_frames]
    per_frame = -(-FRAMES // len(good_frames))
    tally = Tally()
    bad = 0
    for index, frame in enumerate(good_frames):
        for payload in mutant_payloads(templates[index], per_frame, seed=index):
            push_checked(fuzzed, payload, tally)
            bad += 1
        good.push(msg.decode_sensor_frame(msg.encode_sensor_frame(frame)))
    tally.check(f"{bad} malformed frames beside a good session")
    assert bad >= FRAMES
    assert tally.refused > 0.5 * bad  # the mutants do break frames
    assert summary_counts(good.finish()) == summary_counts(offline)
    assert offline.counted == 2


_json = st.recursive(
    st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=6),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=12), children, max_size=4),
    max_leaves=16,
)
_names = st.sampled_from(["SpineBase", "SpineMid", "Neck", "Head", "FootRight", "spinebase", "", "x"])
_coordinate = st.floats() | st.integers() | st.none() | _json
_frames = st.fixed_dictionaries(
    {"t": st.floats() | st.integers() | _json, "joints": st.dictionaries(_names, st.lists(_coordinate, max_size=4))},
    optional={
        "tracking": st.dictionaries(_names, st.sampled_from(["tracked", "inferred", "not_tracked"]) | _json),
        "schema": st.just(1) | _json,
        "extra": _json,
    },
)


@settings(
    max_examples=HYPOTHESIS_EXAMPLES,
    deadline=None,  # time_limit is the per-input bound
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)
@given(st.one_of(_frames, _json, st.binary(max_size=64)))
def test_generated_frames_are_used_or_refused(obj) -> None:
    payload = obj if isinstance(obj, bytes) else json.dumps(obj).encode()  # NaN/Infinity become the tokens
    tally = Tally()
    push_checked(_hypothesis_session(), payload, tally)
    tally.check("generated frame")


_SESSIONS: list[Session] = []


def _hypothesis_session() -> Session:
    """One session takes every generated frame (its clock jumps and resets; it must not break)."""
    if not _SESSIONS:
        _SESSIONS.append(Session(EXERCISE))
    return _SESSIONS[0]


# ------------------------------------------------------------------------------------------ clock


def shifted(frame: Frame, dt: float) -> Frame:
    return Frame(frame.t + dt, frame.positions, frame.tracking)


def test_one_frame_far_in_the_future_does_not_poison_the_session(good_frames: list[Frame]) -> None:
    """The issue's t = 1e15 (now refused as no time in seconds) within the bound: 1e9 s ahead, then back."""
    offline = run_recording(Recording(good_frames, rate_hz=30.0), EXERCISE).summary
    session = Session(EXERCISE)
    middle = len(good_frames) // 2
    results = [session.push(f) for f in good_frames[:middle]]
    rogue = session.push(shifted(good_frames[middle - 1], 1e9))
    results += [session.push(f) for f in good_frames[middle:]]
    resets = [e for e in rogue.events if e.type == "clock_reset"]
    assert len(resets) == 1 and resets[0].sensor_t == pytest.approx(good_frames[middle - 1].t + 1e9)
    back = [e for e in results[middle].events if e.type == "clock_reset"]
    assert len(back) == 1 and back[0].jump < -1e8
    assert not any(r.skipped for r in results)
    times = [r.t for r in results]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))
    summary = session.finish()
    assert summary.counted == offline.counted and summary.partial == offline.partial
    assert summary.duration_s < offline.duration_s + 1.0


def test_a_restarted_sensor_clock_resets_once_and_loses_no_frame(good_frames: list[Frame]) -> None:
    session = Session(EXERCISE)
    first = [session.push(shifted(f, 3600.0)) for f in good_frames[:100]]
    after = [session.push(f) for f in good_frames[100:]]  # the sensor restarted: back by an hour
    assert not any(r.skipped for r in first + after)
    resets = [e for r in first + after for e in r.events if e.type == "clock_reset"]
    assert len(resets) == 1 and resets[0].jump == pytest.approx(good_frames[100].t - good_frames[99].t - 3600.0)
    step = first[-1].t - first[-2].t  # the frame after the jump follows by the last step seen
    assert after[0].t == pytest.approx(first[-1].t + step)
    assert resets[0].offset == pytest.approx(after[0].t - good_frames[100].t)
    assert [r.t for r in after] == pytest.approx([f.t + resets[0].offset for f in good_frames[100:]])


def test_a_frame_slightly_out_of_order_is_still_refused(good_frames: list[Frame]) -> None:
    session = Session(EXERCISE)
    for frame in good_frames[:10]:
        session.push(frame)
    late = session.push(shifted(good_frames[9], -0.5))
    assert late.skipped and "is not after the previous frame" in (late.error or "")
    assert not any(e.type == "clock_reset" for e in late.events)
    assert not session.push(good_frames[10]).skipped


# ------------------------------------------------------------------------------------------ service


def test_the_service_rejects_every_bad_frame_and_keeps_the_good_session_exact(
    good_frames: list[Frame], tmp_path, caplog: pytest.LogCaptureFixture
) -> None:
    endpoint = loopback_endpoint()
    offline = run_recording(Recording(good_frames, rate_hz=30.0), EXERCISE).summary
    templates = [msg.frame_to_json(frame) for frame in good_frames]
    per_frame = -(-SERVICE_FRAMES // len(good_frames))
    bad = [p for i, t in enumerate(templates) for p in mutant_payloads(t, per_frame, seed=10_000 + i)]
    expected, tally = Session(EXERCISE), Tally()  # what the service must say about the bad sensor
    expected_rejections = sum(not push_checked(expected, payload, tally) for payload in bad)
    tally.check(f"{len(bad)} malformed frames through the service")
    caplog.set_level(logging.ERROR, logger="kinescore")
    zservice = open_session(zenoh_config("peer", listen=[endpoint]))
    service = Service(zservice, log_path=tmp_path / "sessions.jsonl")
    try:
        with open_session(zenoh_config("peer", connect=[endpoint])) as client:
            events = Inbox(client, keys.ALL_EVENTS)
            good_id = start_session(client, sensor_id="good", exercise=EXERCISE).session_id
            bad_id = start_session(client, sensor_id="fuzz", exercise=EXERCISE).session_id
            good_sensor, bad_sensor = sensor_publisher(client, "good"), sensor_publisher(client, "fuzz")
            for index, frame in enumerate(good_frames):
                for payload in bad[index * per_frame : (index + 1) * per_frame]:
                    bad_sensor.put(payload)
                good_sensor.put(msg.encode_sensor_frame(frame))

            def rejected() -> list[dict]:
                return [
                    e["event"]
                    for e in list(events.items)
                    if e["session_id"] == bad_id and e["event"]["type"] == "frame_rejected"
                ]

            deadline = time.monotonic() + 60.0
            while len(rejected()) < expected_rejections and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.2)  # any extra rejection would arrive now
            reasons = rejected()
            assert len(reasons) == expected_rejections
            assert all(r["reason"] and "np." not in r["reason"] and "/" + "tmp" not in r["reason"] for r in reasons)
            good_summary = service.stop_session(good_id)
    finally:
        service.close()
        zservice.close()
    errors = [r.getMessage() for r in caplog.records if r.name.startswith("kinescore")]
    assert not errors, errors  # no traceback in the service's log
    assert good_summary.counted == offline.counted == 2
    assert good_summary.frames == offline.frames and good_summary.errors == 0
    assert [r.score for r in good_summary.reps] == [r.score for r in offline.reps]


def test_the_service_passes_a_clock_reset_on_and_does_not_think_it_fell_behind(
    good_frames: list[Frame], tmp_path, caplog: pytest.LogCaptureFixture
) -> None:
    """A sensor restarted an hour back: the session's clock goes on, so the service is not 'behind' it."""
    endpoint = loopback_endpoint()
    caplog.set_level(logging.WARNING, logger="kinescore")
    zservice = open_session(zenoh_config("peer", listen=[endpoint]))
    service = Service(zservice, log_path=tmp_path / "sessions.jsonl")
    try:
        with open_session(zenoh_config("peer", connect=[endpoint])) as client:
            events, frames_out = Inbox(client, keys.ALL_EVENTS), Inbox(client, keys.ALL_FRAMES)
            session_id = start_session(client, sensor_id="restarted", exercise=EXERCISE).session_id
            sensor = sensor_publisher(client, "restarted")
            for frame in [shifted(f, 3600.0) for f in good_frames[:100]] + good_frames[100:]:
                sensor.put(msg.encode_sensor_frame(frame))
            deadline = time.monotonic() + 30.0
            while len(frames_out.items) < len(good_frames) and time.monotonic() < deadline:
                time.sleep(0.05)
            summary = service.stop_session(session_id)
    finally:
        service.close()
        zservice.close()
    resets = [e["event"] for e in events.items if e["event"]["type"] == "clock_reset"]
    assert len(resets) == 1 and resets[0]["jump"] < -3500.0
    assert summary.frames == len(good_frames) and summary.errors == 0
    assert not [r.getMessage() for r in caplog.records if "behind" in r.getMessage()]
