"""`pip install .` ships the built-in exercises and tuning profiles inside the wheel, usable from any directory."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_wheel_carries_its_profiles_and_finds_them_from_anywhere(tmp_path) -> None:
    wheels, target, elsewhere = tmp_path / "wheels", tmp_path / "site", tmp_path / "elsewhere"
    elsewhere.mkdir()
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "wheel", str(ROOT), "--no-deps", "-w", str(wheels)], check=True, timeout=300)
    (wheel,) = wheels.glob("kinescore-*.whl")
    subprocess.run([*pip, "install", "--no-deps", "--target", str(target), str(wheel)], check=True, timeout=300)
    # The installed copy comes first on the path; dependencies come from this environment.
    env = {**os.environ, "PYTHONPATH": str(target)}
    code = "import json, kinescore.resources as r; print(json.dumps([str(r.exercises_dir()), str(r.tuning_profiles_dir())]))"
    where = subprocess.run(
        [sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True, check=True, timeout=120
    )
    exercises, tuning = (Path(p) for p in json.loads(where.stdout))
    assert exercises == target / "kinescore" / "_data" / "exercises"
    assert tuning == target / "kinescore" / "_data" / "tuning_profiles"
    # PEP 561: type checkers read the package's own annotations; the Kinect error model ships with synth.
    assert (target / "kinescore" / "py.typed").is_file()
    assert (target / "kinescore" / "synth" / "kinect_uiprmd_s01.json").is_file()
    listed = subprocess.run(
        [sys.executable, "-m", "kinescore", "profiles", "list", "--json"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    ids = {p["id"] for p in json.loads(listed.stdout)}
    assert {"deep_squat", "stepping", "trunk_tilt_frontal", "hurdle_step"} <= ids
