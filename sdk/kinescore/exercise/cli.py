"""`kinescore profiles`: list the built-in exercise profiles, show one (with --set overrides), validate a file,
upgrade a tuning file of schema 1 to the current schema."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml

from kinescore.exercise.loading import builtin_ids, load_profile, load_tuning_file
from kinescore.exercise.overrides import parse_assignments


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("profiles", help="exercise profiles: list, show, validate")
    commands = parser.add_subparsers(dest="profiles_command", metavar="SUBCOMMAND", required=True)

    listing = commands.add_parser("list", help="the built-in profiles")
    listing.add_argument("--json", action="store_true", help="machine-readable output")
    listing.set_defaults(func=_list)

    show = commands.add_parser("show", help="one profile, after overrides")
    show.add_argument("profile", metavar="ID", help="built-in id, exercise YAML or override YAML file")
    show.add_argument("--json", action="store_true", help="JSON instead of YAML")
    show.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a field, e.g. --set target_rom.knee_angle_r=90 --set reps=12",
    )
    show.set_defaults(func=_show)

    validate = commands.add_parser("validate", help="check an exercise, override or tuning file")
    validate.add_argument("file", metavar="FILE")
    validate.set_defaults(func=_validate)

    upgrade = commands.add_parser("upgrade", help="rewrite a tuning profile file in the current schema")
    upgrade.add_argument("file", metavar="FILE", type=Path, help="a tuning profile (.json), e.g. from kinescore tune")
    upgrade.add_argument("--out", type=Path, help="where to write it (default: FILE itself)")
    upgrade.set_defaults(func=_upgrade)


def _list(args: argparse.Namespace) -> int:
    profiles = [load_profile(profile_id) for profile_id in builtin_ids()]
    if args.json:
        rows = [
            {
                "id": p.id,
                "name": p.exercise.name,
                "sides": p.exercise.sides,
                "reps": p.exercise.reps,
                "joints_of_interest": p.exercise.joints_of_interest,
                "tuning": p.tuning.provenance.method,
            }
            for p in profiles
        ]
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(p.id) for p in profiles)
    for p in profiles:
        print(f"{p.id:<{width}}  {p.exercise.name} ({p.exercise.sides}, {p.exercise.reps} reps)")
    return 0


def _show(args: argparse.Namespace) -> int:
    profile = load_profile(args.profile, parse_assignments(args.overrides))
    data = profile.model_dump(mode="json", exclude_none=True)
    if args.json:
        print(json.dumps(data, indent=2, ensure_ascii=False))
    else:
        print(yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=100), end="")
    return 0


def _validate(args: argparse.Namespace) -> int:
    path = Path(args.file)
    if path.suffix == ".json":
        tuning = load_tuning_file(path)
        print(f"{path}: valid tuning profile '{tuning.id}' ({tuning.provenance.method})")
        return 0
    profile = load_profile(path)
    print(f"{path}: valid profile '{profile.id}' ({profile.exercise.name})")
    return 0


def _upgrade(args: argparse.Namespace) -> int:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # upgrading is what the warning asks for
        tuning = load_tuning_file(args.file)
    out = args.out or args.file
    out.write_text(json.dumps(tuning.to_json(), indent=2) + "\n", encoding="utf-8")
    print(f"{out}: tuning profile '{tuning.id}' in schema {tuning.schema_version}")
    return 0
