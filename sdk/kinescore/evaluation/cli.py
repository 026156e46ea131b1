"""`kinescore evaluate`: accuracy of the CEKF against a marker-based reference (UI-PRMD), JSON and PNG figures."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("evaluate", help="RMSD/CC/SPM of the CEKF against a marker-based reference")
    parser.add_argument("--dataset", choices=["uiprmd"], default="uiprmd")
    parser.add_argument("--data", type=Path, required=True, help="UI-PRMD root (holding 'Segmented Movements')")
    parser.add_argument("--exercise", required=True, help="profile id (deep_squat, hurdle_step, sit_to_stand, ...)")
    parser.add_argument("--subjects", default="1,2", help="comma-separated subject numbers")
    parser.add_argument(
        "--tuning", type=Path, help="tuning profile JSON for the 'optimal' CEKF (default: the built-in)"
    )
    parser.add_argument("--json", type=Path, help="write the result here (it is printed too)")
    parser.add_argument("--figures", type=Path, help="folder for the PNG figures")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from kinescore.extras import require_extra

    require_extra("eval", "kinescore evaluate")
    from kinescore.evaluation.uiprmd import evaluate_uiprmd
    from kinescore.exercise.profile import load_tuning_file
    from kinescore.terminal import progress

    try:
        subjects = [int(s) for s in args.subjects.split(",")]
    except ValueError:
        raise ValueError(f"--subjects takes comma-separated integers, got {args.subjects!r}") from None
    tuning = load_tuning_file(args.tuning) if args.tuning else None
    result = evaluate_uiprmd(args.data, args.exercise, subjects, tuning=tuning, figures=args.figures, track=progress)
    text = json.dumps(result, indent=2)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n", encoding="utf-8")
    print(text)
    return 0
