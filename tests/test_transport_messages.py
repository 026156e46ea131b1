"""Wire messages: the JSON a game gets, the schemas `kinescore schema` writes, the examples in docs/protocol.md."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from kinescore import messages as msg
from kinescore.cli import main
from kinescore.sensors import Frame, RecordingError
from kinescore.sensors.readers.jsonl import frame_to_json
from kinescore.session import Session
from kinescore.transport.sensor import scripted_frames

PROTOCOL = Path(__file__).resolve().parent.parent / "docs" / "protocol.md"


@pytest.fixture(scope="module")
def session_run() -> tuple[Session, list]:
    session = Session("deep_squat", session_id="abc123", overrides={"reps": 2})
    results = [session.push(frame) for frame in scripted_frames("deep_squat", reps=2, seed=2)]
    return session, results


def test_sensor_frame_is_a_jsonl_line_and_bad_ones_say_why() -> None:
    positions = np.full((25, 3), np.nan)
    positions[0] = [0.1, -0.2, 2.5]
    tracking = np.zeros(25, dtype=np.int8)
    tracking[0] = 1  # inferred
    frame = Frame(1.5, positions, tracking)
    payload = msg.encode_sensor_frame(frame)
    assert json.loads(payload) == frame_to_json(frame)
    msg.SensorFrameMessage.model_validate_json(payload)
    back = msg.decode_sensor_frame(payload)
    assert back.t == 1.5 and np.array_equal(back.positions, positions, equal_nan=True)
    assert list(back.tracking) == list(tracking)
    with pytest.raises(RecordingError, match=r"kinescore/sensor/k/skeleton: not valid JSON"):
        msg.decode_sensor_frame(b'{"t": 1,', source="kinescore/sensor/k/skeleton")
    with pytest.raises(RecordingError, match=r"unknown joint 'Spinebase' \(did you mean 'SpineBase'\?\)"):
        msg.decode_sensor_frame(b'{"t": 1, "joints": {"Spinebase": [0, 0, 2]}}')
    with pytest.raises(RecordingError, match="not valid JSON"):
        msg.decode_sensor_frame(b"\xff\xfe")
    with pytest.raises(RecordingError, match="NaN is not valid JSON"):
        msg.decode_sensor_frame(b'{"t": 1, "joints": {"SpineBase": [NaN, 0, 2]}}')
    with pytest.raises(RecordingError, match=r"joints.SpineBase\[0\]: infinite coordinate"):
        msg.decode_sensor_frame(b'{"t": 1.0, "joints": {"SpineBase": [1e999, 0.0, 2.0]}}')


def test_session_results_wrap_into_messages(session_run) -> None:
    session, results = session_run
    frame_messages = [json.loads(msg.encode(msg.wrap(msg.FrameMessage, r))) for r in results]
    assert all(m["schema"] == 2 and m["session_id"] == "abc123" for m in frame_messages)  # frame layout 2
    assert all(
        "pelvis_tx" not in m["angles_deg"] and "pelvis_ty" in m["pelvis_position_m"] for m in frame_messages[-5:]
    )
    assert msg.FrameMessage.model_validate(frame_messages[-1]).angles_deg == results[-1].angles_deg
    # The service's fast encoder writes the same JSON, events and all.
    assert [json.loads(msg.encode_frame(r)) for r in results] == frame_messages
    assert any(m["events"] for m in frame_messages)
    reps = [e for r in results for e in r.events if e.type == "rep_completed"]
    assert len(reps) == 2
    rep_messages = [json.loads(msg.encode(msg.rep_message(e, "abc123", "deep_squat"))) for e in reps]
    for field in ("session_id", "index", "side", "rom", "score", "partial"):
        assert all(field in m for m in rep_messages)
    summary = session.summary().model_dump(mode="json", by_alias=True)
    # A repetition as published is the summary's entry, plus the envelope.
    assert [{k: m[k] for k in summary["reps"][0]} for m in rep_messages] == summary["reps"]
    status = json.loads(msg.encode(msg.wrap(msg.StatusMessage, session.status(), sensor_id="k")))
    assert status["reps_done"] == 2 and status["sensor_id"] == "k" and status["schema"] == 1


def test_start_request_overrides_and_errors() -> None:
    request = msg.StartRequest(sensor_id="k", exercise="deep_squat", set={"reps": 12, "target_rom.knee_angle_r": 90.5})
    assert request.overrides == {"reps": 12, "target_rom.knee_angle_r": 90.5}
    assert json.loads(msg.encode(request))["set"] == request.overrides  # `set` on the wire
    # A client of the first protocol sent "FIELD=VALUE" texts: read as the command line reads --set.
    legacy = b'{"sensor_id": "k", "exercise": "deep_squat", "set": ["reps=12", "repetition.signals.both.sign=-1"]}'
    assert msg.parse_request(msg.StartRequest, legacy, "start").overrides == {
        "reps": 12,
        "repetition.signals.both.sign": -1,
    }
    assert msg.StartRequest(sensor_id="k", exercise="deep_squat", set=None).overrides == {}
    # Keys are read once, as the profile reads them: a padded key is the field it names, and is checked as such.
    assert msg.StartRequest(sensor_id="k", exercise="deep_squat", set={" reps ": 3}).overrides == {"reps": 3}
    for key in ("id ", " tuning_profile", "id.x", "tuning_profile "):
        with pytest.raises(msg.ControlError, match="cannot be set by a client"):
            msg.parse_request(
                msg.StartRequest, json.dumps({"sensor_id": "k", "exercise": "deep_squat", "set": {key: "x"}}), "start"
            )
    with pytest.raises(msg.ControlError, match="cannot be set by a client"):
        msg.parse_request(msg.StartRequest, b'{"sensor_id": "k", "exercise": "deep_squat", "set": ["id =x"]}', "start")
    with pytest.raises(msg.ControlError, match="dotted field path"):
        msg.parse_request(
            msg.StartRequest, b'{"sensor_id": "k", "exercise": "deep_squat", "set": {"reps.": 3}}', "start"
        )
    with pytest.raises(msg.ControlError, match=r"set.reps.*fields: sensor_id, exercise, set, session_id, height_m"):
        msg.parse_request(msg.StartRequest, b'{"sensor_id": "k", "exercise": "x", "set": {"reps": null}}', "start")
    with pytest.raises(msg.ControlError, match="needs a JSON payload"):
        msg.parse_request(msg.StopRequest, None, "stop")
    with pytest.raises(msg.ControlError) as unknown:
        msg.check_exercise("shoulder_abdution")
    assert unknown.value.message.code == "unknown_exercise"
    assert "did you mean 'shoulder_abduction'" in unknown.value.message.error


def test_schema_command_writes_one_schema_per_message(tmp_path, capsys) -> None:
    assert main(["schema", "--out", str(tmp_path)]) == 0
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == sorted(f"{name}.schema.json" for name in msg.MESSAGES)
    rep = json.loads((tmp_path / "rep.schema.json").read_text())
    assert {"schema", "session_id", "index", "side", "rom", "score", "partial"} <= set(rep["properties"])
    assert set(rep["properties"]["side"]["enum"]) == {"left", "right", "both"}
    event = json.loads((tmp_path / "event.schema.json").read_text())
    assert "frame_rejected" in json.dumps(event) and "tracking_lost" in json.dumps(event)


def protocol_examples() -> list[tuple[str, str]]:
    text = PROTOCOL.read_text(encoding="utf-8")
    return re.findall(r"<!-- message: (\w+) -->\n```json\n(.*?)```", text, flags=re.S)


def test_protocol_doc_shows_every_message_and_its_examples_are_valid() -> None:
    examples = protocol_examples()
    shown = {name for name, _ in examples}
    assert shown == set(msg.MESSAGES) - {"stop_reply"}  # the stop reply is the summary
    for name, body in examples:
        obj = json.loads(body)
        msg.MESSAGES[name].model_validate(obj)
        if name not in {"start_request", "stop_request", "sensor_frame"}:
            expected = msg.FRAME_SCHEMA_VERSION if name == "frame" else msg.SCHEMA_VERSION
            assert obj["schema"] == expected, name
    text = PROTOCOL.read_text(encoding="utf-8")
    from kinescore.transport import keys

    for template in (keys.SENSOR_SKELETON, keys.SESSION_FRAME, keys.SESSION_REP, keys.SESSION_EVENT,
                     keys.SESSION_STATUS, keys.SESSION_SUMMARY, keys.PROFILES, keys.CONTROL_START,
                     keys.CONTROL_STOP, keys.SESSION_LIVELINESS):  # fmt: skip
        assert f"`{template}`" in text, template
