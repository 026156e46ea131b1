"""`kinescore schema --out DIR`: one JSON Schema file per wire message, for generating client types.

Feed the files to a code generator (quicktype, datamodel-code-generator, NJsonSchema for Unity/C#, ...);
docs/protocol.md says which key carries which message, and under "Generating client types" the commands
and what the schemas promise (kinescore.messages.json_schemas: open outgoing messages, UnknownEvent).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "schema", help="write a JSON Schema per Zenoh message", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--out", required=True, type=Path, metavar="DIR", help="folder to write <message>.schema.json into"
    )
    parser.set_defaults(func=run)


def write_schemas(out: Path) -> list[Path]:
    from kinescore.messages import json_schemas

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, schema in json_schemas().items():
        path = out / f"{name}.schema.json"
        path.write_text(json.dumps(schema, indent=2) + "\n", encoding="utf-8")
        written.append(path)
    return written


def run(args: argparse.Namespace) -> int:
    for path in write_schemas(args.out):
        print(path)
    return 0
