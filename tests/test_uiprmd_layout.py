"""kinescore.sensors.readers.uiprmd_layout: where UI-PRMD keeps each file, on the test copies of the data
set (tests/data/uiprmd, tests/data/uiprmd_bench: the shipped folder and file names)."""

from __future__ import annotations

from pathlib import Path

import pytest

from kinescore.reference.pairs import trial_paths
from kinescore.sensors.readers.uiprmd_layout import (
    Repetition,
    check_root,
    parse_file_name,
    parse_repetition,
    repetitions,
    uiprmd_movement,
)
from kinescore.tuning.datasets import uiprmd_repetitions

DATA = Path(__file__).parent / "data"
ROOT, BENCH = DATA / "uiprmd", DATA / "uiprmd_bench"


def test_repetitions_need_every_device_and_keep_correct_and_incorrect_apart() -> None:
    assert [r.episode for r in repetitions(ROOT, "m01", 1)] == [1, 2]
    assert repetitions(ROOT, "m02", 1) == []  # Kinect only: no Vicon positions for m02
    assert [r.name for r in repetitions(ROOT, "m02", 1, devices=("Kinect",))] == ["m02_s01_e01"]
    assert [r.label for r in repetitions(BENCH, "m10", 1, correct=False)] == ["m10_s01_e01_inc"]
    assert repetitions(ROOT, "m01", 1, correct=False) == []  # no incorrect folder in this copy
    assert uiprmd_repetitions(ROOT, "m07", 2) == ["m07_s02_e01"]


def test_each_file_of_a_repetition_is_found_by_device_and_kind() -> None:
    incorrect = Repetition("m10", 1, 1, correct=False)
    assert incorrect.path(BENCH, "Kinect", "positions") == (
        BENCH / "Incorrect Segmented Movements" / "Kinect" / "Positions" / "m10_s01_e01_positions_inc.txt.gz"
    )
    assert incorrect.find(BENCH, "Kinect", "angles") is not None
    assert incorrect.find(BENCH, "Vicon", "angles") is None
    kinect, vicon = trial_paths(BENCH, "m10_s01_e01", correct=False)
    assert (kinect.name, vicon.parent.parent.name) == ("m10_s01_e01_positions_inc.txt.gz", "Vicon")
    with pytest.raises(FileNotFoundError, match=r"Vicon angles for m01_s01_e01: looked for .*m01_s01_e01_angles"):
        parse_repetition("m01_s01_e01").path(ROOT, "Vicon", "angles")


def test_file_names_parse_back_to_their_repetition() -> None:
    parsed = parse_file_name("m02_s03_e04_angles_inc.txt")
    assert parsed is not None
    assert (parsed.repetition, parsed.kind, parsed.extension) == (Repetition("m02", 3, 4, False), "angles", ".txt")
    assert parsed.repetition.file_stem("positions") == "m02_s03_e04_positions_inc"
    assert parse_repetition("m02_s03_e04_inc") == parsed.repetition
    for name in ("m2_s03_e04_angles.txt", "m02_s03_e04_angles.csv", "session.jsonl"):
        assert parse_file_name(name) is None
    with pytest.raises(ValueError, match="mMM_sSS_eEE"):
        parse_repetition("deep_squat_1")


def test_a_wrong_root_or_exercise_is_named(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="not a UI-PRMD root"):
        check_root(tmp_path)
    assert uiprmd_movement("shoulder_scaption") == "m10"
    with pytest.raises(ValueError, match="deep_squat \\(m01\\)"):
        uiprmd_movement("squat_lateral_arms")
    with pytest.raises(ValueError, match="'m01'"):
        repetitions(ROOT, "1", 1)
