"""`kinescore bench`: speed, accuracy, latency and real are argparse sub-commands, each with its own
options, and the speed bench reports every figure it promises."""

from __future__ import annotations

import json

import pytest

from kinescore.cli import build_parser, main


def test_each_bench_is_a_subcommand_with_its_own_options() -> None:
    parser = build_parser(["bench"])
    latency = parser.parse_args(["bench", "latency", "--ramp", "1,2", "--skip-single"])
    assert (latency.which, latency.ramp, latency.skip_single) == ("latency", "1,2", True)
    real = parser.parse_args(["bench", "real", "--data", "x", "--json"])
    assert (real.which, real.json) == ("real", True)
    assert parser.parse_args(["bench", "real", "--json", "out.json"]).json == "out.json"
    assert parser.parse_args(["bench", "accuracy", "--markdown", "a.md"]).markdown == "a.md"
    with pytest.raises(SystemExit):  # an option of another bench
        parser.parse_args(["bench", "speed", "--ramp", "1"])
    with pytest.raises(SystemExit):  # no bench named
        parser.parse_args(["bench"])


def test_bench_speed_reports_both_filters_per_frame(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "speed", "--frames", "20", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["frames"] == 20 and result["input"].startswith("synth")
    assert result["cekf_us_per_frame"] > 0 and result["filterpy_us_per_frame"] > 0
    assert result["speedup"] == pytest.approx(result["filterpy_us_per_frame"] / result["cekf_us_per_frame"], rel=0.02)
    assert {"cekf_cpu_us_per_frame", "filterpy_cpu_us_per_frame", "variant", "n_state", "load_average_1min"} <= set(
        result
    )


def test_bench_speed_with_sessions_reports_a_workers_work_per_frame(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "speed", "--frames", "20", "--sessions", "2", "--json"]) == 0
    worker = json.loads(capsys.readouterr().out)["worker"]
    assert (worker["sessions"], worker["exercise"]) == (2, "deep_squat")
    parts = ("decode_us", "filter_step_us", "session_rest_us", "encode_us")
    assert all(worker[part] > 0 for part in parts)
    assert sum(worker[part] for part in parts) == pytest.approx(worker["cpu_us_per_frame"], abs=0.3)  # rounding
    assert worker["filter_step_one_session_us"] > 0
    # The rest of the Session by part, from a second pass over the same sessions (its own frames).
    rest_parts = worker["session_rest_parts_us"]
    assert set(rest_parts) == {"model_measurement", "detector", "feedback", "result"}
    assert all(value > 0 for value in rest_parts.values())
    assert worker["frame_max_us"] >= worker["frame_p99_us"] > 0  # the tail of one frame's whole work
    assert 0 <= worker["frames_over_1ms"] <= 2 * 200 and worker["reinitialisations"] >= 0


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["speed", "--frames", "0"], "--frames"),
        (["speed", "--sessions", "-1"], "--sessions"),
        (["latency", "--ramp", "a"], "--ramp"),
    ],
)
def test_a_bad_bench_option_is_one_clear_line(capsys: pytest.CaptureFixture[str], argv: list[str], named: str) -> None:
    assert main(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
