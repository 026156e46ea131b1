"""`kinescore tune`: tune the filter's Q for one exercise and write a tuning profile (./<id>.tuning.json,
--out, or with --write-builtin the shipped tuning_profiles/<id>.json)."""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
from pathlib import Path

from kinescore.resources import tuning_profiles_dir


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("tune", help="tune the filter's process noise Q for one exercise (eq. 8)")
    parser.add_argument("--exercise", required=True, help="profile id")
    parser.add_argument(
        "--dataset", choices=["synth", "uiprmd"], default="synth", help="where the reference comes from"
    )
    parser.add_argument("--data", type=Path, help="data set root (UI-PRMD: the folder holding 'Segmented Movements')")
    parser.add_argument("--subject", type=int, help="subject to tune on (data sets with subjects)")
    parser.add_argument("--seeds", default="101,102,103", help="scripted sessions to tune on (synth)")
    parser.add_argument("--max-evaluations", type=int, default=25, help="optimiser iterations at most")
    parser.add_argument("--box", default="1e-3,1e2", help="σ² search box LOW,HIGH (default: the paper's eq. 8 bounds)")
    parser.add_argument(
        "--fix",
        action="append",
        default=[],
        metavar="GROUP=SIGMA2",
        help="hold a σ² group of the tuning profile at this value instead of tuning it (repeatable), e.g. "
        "shoulder_rotation=1e-3 for an axial rotation no joint of the cost measures",
    )
    target = parser.add_mutually_exclusive_group()
    target.add_argument("--out", type=Path, help="tuning profile to write (default: ./<exercise>.tuning.json)")
    target.add_argument(
        "--write-builtin",
        action="store_true",
        help="overwrite the shipped tuning_profiles/<exercise>.json (a deliberate re-tuning, with its provenance)",
    )
    parser.set_defaults(func=_run)


def _uiprmd_trials(args: argparse.Namespace, profile):  # noqa: ANN001, ANN202 - Profile, (trials, tuning, data, notes)
    from kinescore.model import BodyModel
    from kinescore.tuning.datasets import (
        measurement_noise_from_data,
        model_joints,
        tuned_joints,
        uiprmd_movement,
        uiprmd_trials,
        with_measurement_noise,
    )

    if args.data is None or args.subject is None:
        raise ValueError("--dataset uiprmd needs --data DIR (a UI-PRMD root) and --subject N")
    model = BodyModel(profile.tuning.model_variant)
    sys.stderr.write(f"reference angles from Vicon ({uiprmd_movement(profile.id)}, subject {args.subject}) ...\n")
    paired = uiprmd_trials(args.data, profile.id, args.subject, model)
    noise, _ = measurement_noise_from_data(paired)
    joints = model_joints(tuned_joints(profile), model)
    trials = [t.tuning_trial(joints) for t in paired]
    alignment = ", ".join(f"{t.name} {t.alignment.offset_s:+.2f} s r={t.alignment.correlation:.2f}" for t in paired)
    data = (
        f"UI-PRMD {args.data} ({uiprmd_movement(profile.id)}, subject {args.subject}, correct repetitions "
        f"{', '.join(t.name for t in paired)}): Kinect positions through the CEKF vs reference angles from the "
        "Vicon markers (kinescore.reference.angles)"
    )
    notes = (
        f"alignment (kinect_t = vicon_t + offset): {alignment}. R from data: per-joint variance of registered "
        "Kinect - Vicon joint centres, model frame (X forward, Y up, Z right)."
    )
    return trials, with_measurement_noise(profile.tuning, noise), data, notes


def _fixed_groups(assignments: list[str]) -> dict[str, float]:
    """`--fix GROUP=SIGMA2` as σ² by group (kinescore.filter.SIGMA2_GROUPS)."""
    from kinescore.filter import SIGMA2_GROUPS

    known = list(SIGMA2_GROUPS)
    values: dict[str, float] = {}
    for text in assignments:
        group, sep, raw = text.partition("=")
        if not sep or group.strip() not in known:
            raise ValueError(f"--fix {text!r}: expected GROUP=SIGMA2 with GROUP one of {', '.join(known)}")
        try:
            values[group.strip()] = float(raw)
        except ValueError:
            raise ValueError(f"--fix {text!r}: {raw!r} is not a number") from None
    return values


def _output_path(args: argparse.Namespace, profile_id: str) -> Path:
    """Where the tuning goes: --out, ./<id>.tuning.json, or with --write-builtin the shipped profile.

    A shipped profile is never written without --write-builtin (a plain `kinescore tune` once overwrote
    tuning_profiles/deep_squat.json and its provenance notes).
    """
    builtin = tuning_profiles_dir() / f"{profile_id}.json"
    if args.write_builtin:
        return builtin
    out = args.out or Path.cwd() / f"{profile_id}.tuning.json"
    shipped = tuning_profiles_dir().resolve()
    if out.resolve().is_relative_to(shipped):
        raise ValueError(f"--out {out}: that is in the shipped tuning profiles; pass --write-builtin to overwrite one")
    return out


def _run(args: argparse.Namespace) -> int:
    from kinescore.exercise import load_profile
    from kinescore.filter.tuning import Provenance
    from kinescore.terminal import progress_bar
    from kinescore.tuning.datasets import synthetic_trials
    from kinescore.tuning.optimal import tune_sigma2

    profile = load_profile(args.exercise)
    out = _output_path(args, profile.id)
    try:
        seeds = tuple(int(s) for s in args.seeds.split(","))
        low, high = (float(v) for v in args.box.split(","))
    except ValueError:
        raise ValueError(f"--seeds takes integers and --box two numbers, got {args.seeds!r} and {args.box!r}") from None
    if args.dataset == "uiprmd":
        trials, start_tuning, data, data_notes = _uiprmd_trials(args, profile)
    else:
        trials, start_tuning = synthetic_trials(profile, seeds), profile.tuning
        data = f"scripted sessions (kinescore.synth, paper noise), seeds {list(seeds)}"
        data_notes = (
            "Scripted truth stands in for a marker-based reference until the exercise is tuned on motion capture."
        )
    fixed = _fixed_groups(args.fix)
    # One step per cost evaluation of the optimiser: the start, then at most --max-evaluations (the
    # finite-difference columns between them are filter runs, counted in the postfix).
    bar = progress_bar(args.max_evaluations + 1, "tune", unit="step")

    def step(filter_runs: int, cost: float) -> None:
        bar.update()
        bar.set_postfix_str(f"RMSD {cost**0.5:.2f}°, {filter_runs} filter runs")

    result = tune_sigma2(
        trials,
        variant=profile.tuning.model_variant,
        base=start_tuning,
        max_evaluations=args.max_evaluations,
        bounds=(low, high),
        fixed=fixed,
        progress=step,
    )
    bar.close()
    sigma2 = {g: round(v, 6) for g, v in result.sigma2.items()}
    tuning = start_tuning.model_copy(
        update={
            "sigma2": sigma2,
            "provenance": Provenance.model_validate(
                {
                    "method": f"optimal (eq. 8, trust-region-reflective on log10 σ², box [{low:g}, {high:g}])"
                    + (f"; held fixed: {', '.join(args.fix)}" if args.fix else ""),
                    "data": data,
                    "date": dt.date.today().isoformat(),
                    "notes": (
                        f"joints: {', '.join(trials[0].joints)}; RMSD {result.rmsd_before_deg:.2f}° -> "
                        f"{result.rmsd_after_deg:.2f}° over {len(trials)} trials, {result.evaluations} filter runs, "
                        f"{result.seconds:.0f} s; mean squared error {result.cost_before:.1f} -> "
                        f"{result.cost_after:.1f} deg². {data_notes}"
                    ),
                }
            ),
        }
    )
    out.write_text(json.dumps(tuning.to_json(), indent=2) + "\n", encoding="utf-8")
    print(
        json.dumps(
            {
                "exercise": profile.id,
                "sigma2": sigma2,
                "rmsd_before_deg": round(result.rmsd_before_deg, 3),
                "rmsd_after_deg": round(result.rmsd_after_deg, 3),
                "cost_before_deg2": round(result.cost_before, 3),
                "cost_after_deg2": round(result.cost_after, 3),
                "seconds": round(result.seconds, 1),
                "out": str(out),
            },
            indent=2,
        )
    )
    return 0
