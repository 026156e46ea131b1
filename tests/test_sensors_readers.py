"""Recording readers: each format on its real sample, JSONL round trip, format detection, and the
error each kind of bad input produces (naming the file and the line)."""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from kinescore.cli import main as cli_main
from kinescore.sensors import KINECT_INDEX, Frame, Recording, RecordingError, TrackingState, read_recording
from kinescore.sensors.readers import FORMATS, detect_format, frame_from_json, frame_to_json, write_jsonl
from kinescore.sensors.readers.uiprmd import angles_path_for

DATA = Path(__file__).parent / "data" / "sensors"
KERAAL = DATA / "G3-Kinect-ELK-P1T1-Unknown-C-0.txt"
KIMORE = DATA / "kimore_JointPosition_from_keraal.csv"
NTU = DATA / "ntu_from_keraal.skeleton"
UIPRMD_ROOT = Path(__file__).parent / "data" / "uiprmd" / "Segmented Movements"
UIPRMD_M07 = UIPRMD_ROOT / "Kinect" / "Positions" / "m07_s01_e01_positions.txt.gz"
UIPRMD_M01 = UIPRMD_ROOT / "Kinect" / "Positions" / "m01_s01_e01_positions.txt.gz"
SAMPLES = {"keraal": KERAAL, "kimore": KIMORE, "ntu": NTU, "uiprmd": UIPRMD_M07}

# Plug-in Gait order of the 39 UI-PRMD Vicon points (see tests/data/SOURCE.md).
VICON_MARKERS = [
    "LFHD", "RFHD", "LBHD", "RBHD", "C7", "T10", "CLAV", "STRN", "RBAK", "LSHO", "LUPA", "LELB", "LFRM",
    "LWRA", "LWRB", "LFIN", "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN", "LASI", "RASI", "LPSI",
    "RPSI", "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE",
]  # fmt: skip
J = KINECT_INDEX


def vicon_markers(name: str) -> dict[str, np.ndarray]:
    """UI-PRMD Vicon positions (mm, lab frame, z up) -> marker name: (n, 3) metres."""
    table = np.loadtxt(UIPRMD_ROOT / "Vicon" / "Positions" / f"{name}_positions.txt.gz", delimiter=",")
    table = table.reshape(len(table), len(VICON_MARKERS), 3) / 1000.0
    return {marker: table[:, i] for i, marker in enumerate(VICON_MARKERS)}


def bone(positions: np.ndarray, a: str, b: str) -> float:
    return float(np.nanmedian(np.linalg.norm(positions[:, J[b]] - positions[:, J[a]], axis=-1)))


def assert_plausible_body(recording: Recording) -> None:
    """Metres, camera space, subject facing the camera with their right on +x."""
    p = recording.positions()
    assert p.shape == (len(recording), 25, 3)
    assert 0.35 < bone(p, "SpineBase", "SpineShoulder") < 0.65
    assert 0.2 < bone(p, "ShoulderLeft", "ShoulderRight") < 0.5
    assert 0.2 < bone(p, "ShoulderRight", "ElbowRight") < 0.4
    assert 0.25 < bone(p, "HipRight", "KneeRight") < 0.55
    assert 1.0 < np.nanmedian(p[:, J["SpineBase"], 2]) < 5.0
    assert np.nanmedian(p[:, J["ShoulderRight"], 0] - p[:, J["ShoulderLeft"], 0]) > 0.15
    assert np.nanmedian(p[:, J["HipRight"], 0] - p[:, J["HipLeft"], 0]) > 0.05
    # Feet point toward the camera (-z): the subject faces it.
    assert np.nanmedian(p[:, J["FootRight"], 2] - p[:, J["AnkleRight"], 2]) < -0.03
    np.testing.assert_allclose(np.diff(recording.times), 1.0 / recording.rate_hz)


def write_lines(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n")
    return path


def gunzip_lines(path: Path) -> list[str]:
    return gzip.decompress(path.read_bytes()).decode().splitlines()


def sample_lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def expect_error(path: Path, line: int | None, *fragments: str, format: str | None = None) -> RecordingError:
    with pytest.raises(RecordingError) as caught:
        read_recording(path, format=format)
    message = str(caught.value)
    assert path.name in message
    if line is not None:
        assert caught.value.line == line
        assert f"line {line}:" in message
    for fragment in fragments:
        assert fragment in message, message
    return caught.value


# ---- each format on its sample -------------------------------------------------------------------


def test_keraal_sample() -> None:
    recording = read_recording(KERAAL)
    assert (recording.format, len(recording), recording.rate_hz) == ("keraal", 193, 30.0)
    assert_plausible_body(recording)
    assert (np.stack([f.tracking for f in recording.frames]) == TrackingState.TRACKED).all()
    first = np.loadtxt(KERAAL, max_rows=1).reshape(25, 7)[:, :3]
    np.testing.assert_array_equal(recording.frames[0].positions, first)


def test_kimore_sample() -> None:
    recording = read_recording(KIMORE)
    assert (recording.format, len(recording), recording.rate_hz) == ("kimore", 60, 30.0)
    assert_plausible_body(recording)
    keraal = read_recording(KERAAL).positions()[:60]
    thumb = J["ThumbLeft"]
    # Zeros with state 0 in the file: missing, the rest equals the recording it was made from.
    for index in range(40, 44):
        assert recording.frames[index].tracking[thumb] == TrackingState.NOT_TRACKED
        assert np.isnan(recording.frames[index].positions[thumb]).all()
    np.testing.assert_allclose(recording.positions()[:40], keraal[:40], atol=1e-6)
    states = np.stack([f.tracking for f in recording.frames])
    assert (states == TrackingState.INFERRED).any() and (states[:, J["SpineBase"]] == TrackingState.TRACKED).all()


def test_ntu_sample_keeps_the_main_body() -> None:
    recording = read_recording(NTU)
    assert (recording.format, len(recording), recording.rate_hz) == ("ntu", 60, 30.0)
    assert_plausible_body(recording)
    keraal = read_recording(KERAAL).positions()[:60]
    # Frames 20-24 list a false detection first: the subject is still the one kept.
    np.testing.assert_allclose(recording.positions()[20:25], keraal[20:25], atol=1e-6)
    assert recording.metadata["body_id"] == "72057594037931101"
    # Frame 10 has no body at all.
    assert (recording.frames[10].tracking == TrackingState.NOT_TRACKED).all()
    assert np.isnan(recording.frames[10].positions).all()


def test_uiprmd_sample_shape_and_joints() -> None:
    recording = read_recording(UIPRMD_M07)
    assert (recording.format, len(recording), recording.rate_hz) == ("uiprmd", 63, 30.0)
    assert_plausible_body(recording)
    tracking = recording.frames[0].tracking
    for missing in ("HandLeft", "HandRight", "HandTipLeft", "ThumbLeft", "HandTipRight", "ThumbRight"):
        assert tracking[J[missing]] == TrackingState.NOT_TRACKED
    assert tracking[J["WristRight"]] == TrackingState.TRACKED
    assert Path(recording.metadata["angles_file"]).name == "m07_s01_e01_angles.txt.gz"


def test_uiprmd_matches_vicon_m07_shoulder_abduction() -> None:
    """m07 s01 e01 (right shoulder abduction): compare with the Vicon markers of the same repetition."""
    p = read_recording(UIPRMD_M07).positions()
    vicon = vicon_markers("m07_s01_e01")
    vicon_head = np.mean([vicon[m] for m in ("LFHD", "RFHD", "LBHD", "RBHD")], axis=0)
    vicon_wrist = (vicon["RWRA"] + vicon["RWRB"]) / 2
    # The right arm is the one that rises, in both systems, and it is on the subject's right (+x).
    assert np.ptp(p[:, J["WristRight"], 1]) > 0.8 > 0.1 > np.ptp(p[:, J["WristLeft"], 1])
    assert np.ptp(vicon_wrist[:, 2]) > 0.8
    assert np.median(p[:, J["WristRight"], 0] - p[:, J["SpineBase"], 0]) > 0.1
    # Peak wrist height above the head: 0.25 m (Kinect) vs 0.28 m (Vicon).
    kinect_peak = np.max(p[:, J["WristRight"], 1] - p[:, J["Head"], 1])
    vicon_peak = np.max(vicon_wrist[:, 2] - vicon_head[:, 2])
    assert abs(kinect_peak - vicon_peak) < 0.06
    # Segment lengths against marker distances (markers sit on the skin, a few cm off the centres).
    forearm = np.median(np.linalg.norm(vicon_wrist - vicon["RELB"], axis=-1))
    upper_arm = np.median(np.linalg.norm(vicon["RELB"] - vicon["RSHO"], axis=-1))
    assert abs(bone(p, "ElbowRight", "WristRight") - forearm) < 0.04
    assert abs(bone(p, "ShoulderRight", "ElbowRight") - upper_arm) < 0.05
    # Standing height: Kinect head to ankle vs Vicon head markers to ankle markers.
    kinect_height = np.median(p[:, J["Head"], 1] - p[:, J["AnkleRight"], 1])
    vicon_height = np.median(vicon_head[:, 2] - vicon["RANK"][:, 2])
    assert abs(kinect_height - vicon_height) < 0.15


def test_uiprmd_matches_vicon_m01_deep_squat() -> None:
    p = read_recording(UIPRMD_M01).positions()
    vicon = vicon_markers("m01_s01_e01")
    waist_drop = np.ptp(p[:, J["SpineBase"], 1])
    asis_drop = np.ptp((vicon["LASI"][:, 2] + vicon["RASI"][:, 2]) / 2)
    assert 0.45 < waist_drop < 0.75
    assert abs(waist_drop - asis_drop) < 0.08


def test_uiprmd_plain_text_and_angles_lookup(tmp_path: Path) -> None:
    tree = tmp_path / "Kinect"
    for sub, name in (("Positions", "m07_s01_e01_positions"), ("Angles", "m07_s01_e01_angles")):
        (tree / sub).mkdir(parents=True)
        with gzip.open(UIPRMD_ROOT / "Kinect" / sub / f"{name}.txt.gz", "rb") as src:
            (tree / sub / f"{name}.txt").write_bytes(src.read())
    plain = tree / "Positions" / "m07_s01_e01_positions.txt"
    assert angles_path_for(plain) == tree / "Angles" / "m07_s01_e01_angles.txt"
    assert detect_format(plain) == "uiprmd"
    np.testing.assert_array_equal(read_recording(plain).positions(), read_recording(UIPRMD_M07).positions())


def test_uiprmd_errors(tmp_path: Path) -> None:
    positions = tmp_path / "Positions" / "m02_s03_e04_positions_inc.txt"
    positions.parent.mkdir()
    (tmp_path / "Angles").mkdir()
    rows = gunzip_lines(UIPRMD_M07)[:5]
    write_lines(positions, rows)
    expect_error(positions, None, "angles file", "m02_s03_e04_angles_inc.txt", "does not exist")

    angle_rows = gunzip_lines(UIPRMD_ROOT / "Kinect" / "Angles" / "m07_s01_e01_angles.txt.gz")
    angles = write_lines(tmp_path / "Angles" / "m02_s03_e04_angles_inc.txt", angle_rows[:4])
    error = expect_error(positions, None, "has 4 frames", "has 5")
    assert error.source == str(angles)

    write_lines(angles, angle_rows[:5])
    assert len(read_recording(positions)) == 5
    with_nan = rows.copy()
    fields = with_nan[2].split(",")
    fields[40] = "nan"
    with_nan[2] = ",".join(fields)
    write_lines(positions, with_nan)
    expect_error(positions, 3, "column 41 (Right hand y)", "NaN is not allowed")
    expect_error(angles, None, "angles file; give the positions file", format="uiprmd")


# ---- JSONL -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", sorted(SAMPLES))
def test_jsonl_round_trip_is_exact(fmt: str, tmp_path: Path) -> None:
    original = read_recording(SAMPLES[fmt])
    out = write_jsonl(original, tmp_path / "rec.jsonl")
    back = read_recording(out)
    assert detect_format(out) == "jsonl"
    assert back.format == "jsonl" and back.rate_hz == original.rate_hz and len(back) == len(original)
    np.testing.assert_array_equal(back.times, original.times)
    np.testing.assert_array_equal(back.positions(), original.positions())
    np.testing.assert_array_equal(
        np.stack([f.tracking for f in back.frames]), np.stack([f.tracking for f in original.frames])
    )
    assert back.metadata["original_source_format"] == fmt
    header = json.loads(out.read_text().splitlines()[0])
    assert header["kinescore_recording"] == 1 and header["units"] == "m"


def test_frame_json_object() -> None:
    positions = np.full((25, 3), np.nan)
    positions[J["SpineBase"]] = [0.1, -0.2, 2.5]
    positions[J["Head"]] = [0.1, np.nan, 2.4]
    tracking = np.zeros(25, dtype=np.int8)
    tracking[J["SpineBase"]] = TrackingState.INFERRED
    obj = frame_to_json(Frame(1.5, positions, tracking))
    assert obj == {
        "schema": 1,
        "t": 1.5,
        "joints": {"SpineBase": [0.1, -0.2, 2.5], "Head": [0.1, None, 2.4]},
        "tracking": {"SpineBase": "inferred", "Head": "not_tracked"},
    }
    back = frame_from_json(json.loads(json.dumps(obj)))
    np.testing.assert_array_equal(back.positions, positions)
    np.testing.assert_array_equal(back.tracking, tracking)
    # Tracking may be left out: a joint with coordinates is then tracked.
    minimal = frame_from_json({"t": 0, "joints": {"HandRight": [0.3, 0.2, 2.0]}})
    assert minimal.tracking[J["HandRight"]] == TrackingState.TRACKED
    assert (np.delete(minimal.tracking, J["HandRight"]) == TrackingState.NOT_TRACKED).all()


@pytest.mark.parametrize(
    ("obj", "fragment"),
    [
        ({"t": 0, "joints": {"HandRigth": [0, 0, 1]}}, "unknown joint 'HandRigth' (did you mean 'HandRight'?)"),
        ({"t": 0, "joints": {"Head": [0, 1]}}, "joints.Head: expected [x, y, z]"),
        ({"t": 0, "joints": {"Head": [0, "a", 1]}}, "joints.Head[1]: 'a' is not a number"),
        ({"t": 0, "joints": {}, "tracking": {"Head": "yes"}}, "tracking.Head: 'yes' is not one of"),
        ({"joints": {}}, "no time field 't'"),
        ({"t": None, "joints": {}}, "field 't': None is not a finite number"),
        ({"t": 0, "joint": {}}, "unknown frame field 'joint' (did you mean 'joints'?)"),
        ({"t": 0, "joints": {}, "schema": 2}, "frame schema 2 is not supported"),
        ([1, 2], "must be a JSON object"),
        # The same with float times and coordinates, the shape a live sensor sends (the fast path's input).
        ({"t": 0.5, "joints": {"HandRigth": [0.0, 0.0, 1.0]}}, "unknown joint 'HandRigth'"),
        ({"t": 0.5, "joints": {"Head": [0.0, 1.0]}}, "joints.Head: expected [x, y, z]"),
        ({"t": 0.5, "joints": {"Head": [0.0, "1.0", 1.0]}}, "joints.Head[1]: '1.0' is not a number"),
        ({"t": 0.5, "joints": {"Head": [0.0, True, 1.0]}}, "joints.Head[1]: True is not a number"),
        ({"t": 0.5, "joints": {"Head": [0.0, 1.0, 1e999]}}, "joints.Head[2]: infinite coordinate"),
        ({"t": 0.5, "joints": {"Head": [0.0, 1.0, 1.0]}, "tracking": {"Head": 2}}, "tracking.Head: 2 is not one of"),
        ({"t": 1e999, "joints": {"Head": [0.0, 1.0, 1.0]}}, "field 't': inf is not a finite number"),
    ],
)
def test_frame_from_json_errors(obj: object, fragment: str) -> None:
    with pytest.raises(RecordingError) as caught:
        frame_from_json(obj, source="sensors/kinect0", line=7)
    assert str(caught.value).startswith("sensors/kinect0, line 7: ")
    assert fragment in str(caught.value)


def test_jsonl_without_header_and_with_units(tmp_path: Path) -> None:
    frames = [
        {"t": k / 30, "joints": {"SpineBase": [0.0, 0.0, 2.0 + k], "SpineShoulder": [0.0, 0.5, 2.0 + k]}}
        for k in range(3)
    ]
    plain = write_lines(tmp_path / "plain.jsonl", [json.dumps(f) for f in frames])
    recording = read_recording(plain)
    assert recording.rate_hz == pytest.approx(30.0) and recording.metadata["rate_hz_estimated"]
    in_mm = [{"t": f["t"], "joints": {k: [v * 1000 for v in xyz] for k, xyz in f["joints"].items()}} for f in frames]
    header = {"kinescore_recording": 1, "units": "mm", "rate_hz": 30}
    mm = write_lines(tmp_path / "mm.jsonl", [json.dumps(header)] + [json.dumps(f) for f in in_mm])
    np.testing.assert_allclose(read_recording(mm).positions(), recording.positions())
    # Same millimetre values declared as metres: refused, and the error says why.
    header["units"] = "m"
    wrong = write_lines(tmp_path / "wrong.jsonl", [json.dumps(header)] + [json.dumps(f) for f in in_mm])
    expect_error(wrong, None, "look like millimetres", "divide by 1000")


def test_jsonl_errors(tmp_path: Path) -> None:
    good = [json.dumps({"t": k / 30, "joints": {"SpineBase": [0.0, 0.0, 2.0]}}) for k in range(4)]
    header = json.dumps({"kinescore_recording": 1, "units": "m"})
    lines = [header, good[0], good[2], good[1], good[3]]
    expect_error(write_lines(tmp_path / "order.jsonl", lines), 4, "frames out of order")
    expect_error(write_lines(tmp_path / "dup.jsonl", [good[0], good[0]]), 2, "is not after")
    expect_error(write_lines(tmp_path / "json.jsonl", [good[0], good[1][:-3]]), 2, "not valid JSON")
    nan_time = '{"t": NaN, "joints": {}}'
    expect_error(write_lines(tmp_path / "nan.jsonl", [good[0], nan_time]), 2, "NaN is not valid JSON")
    expect_error(write_lines(tmp_path / "late_header.jsonl", [good[0], header]), 2, "header line may only be")
    bad_units = json.dumps({"kinescore_recording": 1, "units": "inch"})
    expect_error(write_lines(tmp_path / "units.jsonl", [bad_units, good[0]]), 1, "'units': 'inch'")
    expect_error(write_lines(tmp_path / "only_header.jsonl", [header]), None, "holds no frames")


# ---- detection and bad input common to all formats ----------------------------------------------


def test_detection_by_content(tmp_path: Path) -> None:
    for fmt, path in SAMPLES.items():
        assert detect_format(path) == fmt
        renamed = tmp_path / f"renamed_{fmt}.dat"
        shutil.copyfile(path, renamed)
        if fmt == "uiprmd":  # the angles file must still be found beside it
            continue
        assert detect_format(renamed) == fmt
        assert read_recording(renamed).format == fmt


def test_unknown_and_undetectable_format(tmp_path: Path) -> None:
    error = expect_error(KERAAL, None, "unknown recording format 'c3d'", format="c3d")
    for name in FORMATS:
        assert name in str(error)
    odd = write_lines(tmp_path / "odd.txt", ["1 2 3", "4 5 6"])
    expect_error(odd, None, "cannot tell the recording format", "jsonl, kimore, keraal, uiprmd, ntu")


@pytest.mark.parametrize("fmt", sorted(SAMPLES))
def test_empty_file(fmt: str, tmp_path: Path) -> None:
    empty = write_lines(tmp_path / "m01_s01_e01_positions.txt", ["", "  "])
    expect_error(empty, None, "empty", format=fmt)


@pytest.mark.parametrize(("fmt", "delimiter", "n_columns"), [("keraal", " ", 175), ("kimore", ",", 100)])
def test_malformed_rows(fmt: str, delimiter: str, n_columns: int, tmp_path: Path) -> None:
    lines = sample_lines(SAMPLES[fmt])
    first = next(i for i, line in enumerate(lines) if line.strip())
    short = lines.copy()
    short[first + 3] = delimiter.join(short[first + 3].split(delimiter)[:-3])
    expect_error(write_lines(tmp_path / "short.txt", short), first + 4, f"expected {n_columns} values", format=fmt)
    text = lines.copy()
    fields = text[first + 5].split(delimiter)
    fields[13] = "1.2.3"
    text[first + 5] = delimiter.join(fields)
    expect_error(
        write_lines(tmp_path / "text.txt", text), first + 6, "column 14", "'1.2.3' is not a number", format=fmt
    )


def test_kimore_bad_tracking_state(tmp_path: Path) -> None:
    lines = sample_lines(KIMORE)
    fields = lines[5].split(",")
    fields[7] = "5"  # SpineMid tracking state
    lines[5] = ",".join(fields)
    expect_error(write_lines(tmp_path / "state.csv", lines), 6, "column 8 (SpineMid tracking state)", "not 0, 1 or 2")


@pytest.mark.parametrize(("scale", "unit"), [(1000.0, "millimetres"), (100.0, "centimetres")])
def test_wrong_units_detected(scale: float, unit: str, tmp_path: Path) -> None:
    table = np.loadtxt(KERAAL, max_rows=20).reshape(20, 25, 7)
    table[:, :, :3] *= scale
    path = tmp_path / "scaled.txt"
    np.savetxt(path, table.reshape(20, 175), fmt="%.6f")
    expect_error(path, None, f"look like {unit}, not metres", format="keraal")


def test_missing_joints_become_not_tracked(tmp_path: Path) -> None:
    table = np.loadtxt(KERAAL, max_rows=5).reshape(5, 25, 7)
    table[1, J["HandLeft"], :3] = 0.0
    table[2, J["KneeRight"], :3] = np.nan
    path = tmp_path / "holes.txt"
    np.savetxt(path, table.reshape(5, 175), fmt="%.6f")
    recording = read_recording(path, format="keraal")
    assert recording.frames[1].tracking[J["HandLeft"]] == TrackingState.NOT_TRACKED
    assert recording.frames[2].tracking[J["KneeRight"]] == TrackingState.NOT_TRACKED
    assert np.isnan(recording.frames[2].positions[J["KneeRight"]]).all()
    assert recording.frames[0].tracking[J["KneeRight"]] == TrackingState.TRACKED


def test_ntu_errors(tmp_path: Path) -> None:
    lines = sample_lines(NTU)
    expect_error(
        write_lines(tmp_path / "cut.skeleton", lines[:100]), 100, "ends early", "joint 13 (HipLeft) of frame 4, body 1"
    )
    bad_count = lines.copy()
    bad_count[3] = "24"
    expect_error(write_lines(tmp_path / "count.skeleton", bad_count), 4, "joint count of frame 1, body 1 is 24")
    bad_joint = lines.copy()
    bad_joint[5] = " ".join(bad_joint[5].split()[:-1])
    expect_error(write_lines(tmp_path / "joint.skeleton", bad_joint), 6, "joint SpineMid: expected 12 values")
    bad_state = lines.copy()
    bad_state[4] = bad_state[4][:-1] + "7"
    expect_error(write_lines(tmp_path / "state.skeleton", bad_state), 5, "SpineBase trackingState", "not 0, 1 or 2")
    extra = [*lines, "1"]
    expect_error(write_lines(tmp_path / "extra.skeleton", extra), len(extra), "unexpected content after the 60")


# ---- command line ---------------------------------------------------------------------------------


def test_cli_convert(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "keraal.jsonl"
    assert cli_main(["convert", str(KERAAL), "--out", str(out)]) == 0
    assert "193 frames" in capsys.readouterr().out
    np.testing.assert_array_equal(read_recording(out).positions(), read_recording(KERAAL).positions())
    bad = write_lines(tmp_path / "bad.txt", ["1 2 3"])
    assert cli_main(["convert", str(bad), "--format", "keraal", "--out", str(tmp_path / "x.jsonl")]) == 2
    assert "bad.txt, line 1: expected 175 values, found 3" in capsys.readouterr().err


def test_missing_file_and_directory(tmp_path: Path) -> None:
    expect_error(tmp_path / "nothing.jsonl", None, "no such file")
    expect_error(tmp_path, None, "is a directory", format="keraal")
    gz = tmp_path / "rec.jsonl.gz"
    gz.write_bytes(gzip.compress(write_jsonl(read_recording(KIMORE), tmp_path / "rec.jsonl").read_bytes()))
    assert detect_format(gz) == "jsonl"
    np.testing.assert_array_equal(read_recording(gz).positions(), read_recording(KIMORE).positions())


def test_well_formed_fast_path_equals_the_field_by_field_reading() -> None:
    """Sensor messages take a wholesale-checked path; it must read exactly what the checked one reads."""
    from kinescore.sensors.readers import jsonl
    from kinescore.synth import synthesize

    objs = []
    for k, frame in enumerate(synthesize("stepping", reps=2, seed=3, noise="paper").recording.frames[::5]):
        positions, tracking = frame.positions.copy(), frame.tracking.copy()
        positions[k % 25] = np.nan  # a joint not delivered
        tracking[(k + 3) % 25] = TrackingState.INFERRED
        objs.append(json.loads(json.dumps(frame_to_json(Frame(frame.t, positions, tracking)))))
    assert all(len(o["joints"]) == 24 for o in objs) and all("inferred" in o["tracking"].values() for o in objs)
    # Its shortcuts too: every joint in the Kinect's order, the joints or the states in another order, no states.
    whole = [
        json.loads(json.dumps(frame_to_json(f))) for f in synthesize("deep_squat", reps=1, seed=1).recording.frames[::9]
    ]
    assert all(len(o["joints"]) == 25 for o in whole)
    for obj in whole[:4] + objs[:4]:
        objs.append({**obj, "joints": dict(reversed(obj["joints"].items()))})
        objs.append({**obj, "tracking": dict(reversed(obj["tracking"].items()))})
        objs.append({key: value for key, value in obj.items() if key != "tracking"})
    for obj in whole + objs:
        fast = jsonl._well_formed_frame(obj, 1.0)
        assert fast is not None
        checked = jsonl._checked_frame(obj, "<test>", None, 1.0)
        assert fast.t == checked.t
        np.testing.assert_array_equal(fast.positions, checked.positions)
        np.testing.assert_array_equal(fast.tracking, checked.tracking)
