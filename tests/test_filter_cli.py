"""`kinescore filter`: a recording in, a CSV of angles and lengths and an OpenSim .mot out."""

from __future__ import annotations

import csv

import numpy as np

from kinescore.cli import main
from kinescore.model import BodyModel
from kinescore.sensors import Frame, Recording, write_jsonl
from kinescore.sensors.kinect import N_KINECT_JOINTS, TrackingState
from kinescore.sensors.mapping import KINECT_OF_CENTRE, model_to_camera

from conftest import synthetic_session


def kinect_frames(model: BodyModel, n: int) -> tuple[list[Frame], np.ndarray]:
    times, truth, centres = synthetic_session(model, n, seed=9, noise_m=0.005)
    frames = []
    for t, c in zip(times, centres, strict=True):
        positions = np.full((N_KINECT_JOINTS, 3), np.nan)
        positions[KINECT_OF_CENTRE] = model_to_camera(c)
        tracking = np.where(np.isfinite(positions).all(axis=1), TrackingState.TRACKED, TrackingState.NOT_TRACKED)
        frames.append(Frame(t, positions, tracking))
    return frames, truth


def test_filter_writes_csv_and_mot(tmp_path, model: BodyModel, capsys) -> None:
    frames, truth = kinect_frames(model, 60)
    frames[12] = Frame(frames[12].t, np.full((25, 3), np.nan), np.zeros(25))  # the person left for a frame
    recording = write_jsonl(Recording(frames, rate_hz=30.0), tmp_path / "rec.jsonl")
    out_csv, out_mot = tmp_path / "angles.csv", tmp_path / "angles.mot"

    code = main(["filter", str(recording), "--out", str(out_csv), "--mot", str(out_mot), "--smooth"])
    assert code == 0
    assert "60 frames filtered and smoothed" in capsys.readouterr().err

    with open(out_csv, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 60
    assert list(rows[0])[:4] == ["time", "pelvis_tx", "pelvis_ty", "pelvis_tz"]
    assert "knee_angle_r" in rows[0] and "thigh_r_length" in rows[0]
    knee = np.array([float(r["knee_angle_r"]) for r in rows])
    truth_deg = np.rad2deg(truth[:, model.index("knee_angle_r")])
    assert np.sqrt(np.mean((knee[20:] - truth_deg[20:]) ** 2)) < 10.0  # degrees, not radians
    assert 0.2 < float(rows[-1]["thigh_r_length"]) < 0.7
    assert rows[12]["predicted_only"] == "1" and rows[12]["n_used"] == "0"

    lines = out_mot.read_text().splitlines()
    assert lines[1:6] == ["version=1", "nRows=60", f"nColumns={model.n_coords + 1}", "inDegrees=yes", "endheader"]
    header = lines[6].split("\t")
    assert header[0] == "time" and header[1:] == list(model.coordinate_names)
    assert len(lines) == 7 + 60 and len(lines[7].split("\t")) == model.n_coords + 1


def test_filter_reports_a_recording_without_a_person(tmp_path, capsys) -> None:
    # One joint tracked (a recording without any is refused by the reader already, docs/formats.md).
    positions = np.full((25, 3), np.nan)
    positions[0] = (0.1, 0.9, 2.5)
    blank = [Frame(k / 30, positions, np.full(25, 2)) for k in range(5)]
    recording = write_jsonl(Recording(blank), tmp_path / "empty.jsonl")
    code = main(["filter", str(recording), "--out", str(tmp_path / "a.csv")])
    assert code == 2
    assert "no frame has enough joint centres" in capsys.readouterr().err
