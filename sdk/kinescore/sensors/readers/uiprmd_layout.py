"""Where UI-PRMD keeps its files: the one module that knows the data set's folders and file names.

A UI-PRMD root (as the data set ships it, e.g. /work/shared/datasets/UI-PRMD) holds
``Segmented Movements/`` (correct repetitions) and ``Incorrect Segmented Movements/``, each with
``{Kinect,Vicon}/{Positions,Angles}/mMM_sSS_eEE_{positions,angles}[_inc].txt[.gz]``: movement MM
(m01..m10), subject SS, episode (repetition) EE, ``_inc`` on every incorrect file. The Kinect and
Vicon files of one repetition share the mMM_sSS_eEE name. Readers of the files' contents are
elsewhere (kinescore.sensors.readers.uiprmd for Kinect, kinescore.reference.markers for Vicon).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

Device = Literal["Kinect", "Vicon"]
Kind = Literal["positions", "angles"]

FOLDERS: dict[bool, str] = {True: "Segmented Movements", False: "Incorrect Segmented Movements"}  # by `correct`
EXTENSIONS = (".txt.gz", ".txt")
# The built-in exercise of each UI-PRMD movement (the data set's m01..m10, docs/exercises.md).
UIPRMD_MOVEMENTS: dict[str, str] = {
    "deep_squat": "m01",
    "hurdle_step": "m02",
    "inline_lunge": "m03",
    "side_lunge": "m04",
    "sit_to_stand": "m05",
    "straight_leg_raise": "m06",
    "shoulder_abduction": "m07",
    "shoulder_extension": "m08",
    "shoulder_rotation": "m09",
    "shoulder_scaption": "m10",
}
_FILE_NAME = re.compile(
    r"(?P<movement>m\d\d)_s(?P<subject>\d\d)_e(?P<episode>\d\d)_(?P<kind>positions|angles)(?P<inc>_inc)?"
    r"(?P<ext>\.txt(?:\.gz)?)"
)


@dataclass(frozen=True)
class Repetition:
    """One UI-PRMD repetition: movement "m01".."m10", subject, episode, correct or incorrect."""

    movement: str
    subject: int
    episode: int
    correct: bool = True

    @property
    def name(self) -> str:
        """mMM_sSS_eEE, the name the Kinect and Vicon files share (without `_inc`)."""
        return f"{self.movement}_s{self.subject:02d}_e{self.episode:02d}"

    @property
    def label(self) -> str:
        """The name with `_inc` for an incorrect repetition: unique across both folders."""
        return self.name + ("" if self.correct else "_inc")

    def file_stem(self, kind: Kind) -> str:
        return f"{self.name}_{kind}{'' if self.correct else '_inc'}"

    def folder(self, root: str | Path, device: Device, kind: Kind) -> Path:
        return Path(root) / FOLDERS[self.correct] / device / kind.capitalize()

    def find(self, root: str | Path, device: Device, kind: Kind) -> Path | None:
        """The repetition's file under root (.txt.gz or .txt), or None when there is none."""
        folder = self.folder(root, device, kind)
        for ext in EXTENSIONS:
            if (folder / f"{self.file_stem(kind)}{ext}").is_file():
                return folder / f"{self.file_stem(kind)}{ext}"
        return None

    def path(self, root: str | Path, device: Device, kind: Kind) -> Path:
        """The repetition's file under root; FileNotFoundError naming the file looked for when it is missing."""
        found = self.find(root, device, kind)
        if found is None:
            expected = self.folder(root, device, kind) / f"{self.file_stem(kind)}{EXTENSIONS[0]}"
            raise FileNotFoundError(f"no {device} {kind} for {self.label}: looked for {expected} (or .txt)")
        return found


@dataclass(frozen=True)
class UiprmdFile:
    """What a UI-PRMD file name says: its repetition, positions or angles, and its extension."""

    repetition: Repetition
    kind: Kind
    extension: str


def parse_file_name(name: str) -> UiprmdFile | None:
    """mMM_sSS_eEE_{positions,angles}[_inc].txt[.gz] -> UiprmdFile; None for any other name."""
    match = _FILE_NAME.fullmatch(name)
    if match is None:
        return None
    repetition = Repetition(match["movement"], int(match["subject"]), int(match["episode"]), match["inc"] is None)
    kind: Kind = "positions" if match["kind"] == "positions" else "angles"
    return UiprmdFile(repetition, kind, match["ext"])


def parse_repetition(name: str) -> Repetition:
    """ "m01_s01_e01" or "m01_s01_e01_inc" -> Repetition; ValueError for anything else."""
    match = re.fullmatch(r"(m\d\d)_s(\d\d)_e(\d\d)(_inc)?", name)
    if match is None:
        raise ValueError(f"not a UI-PRMD repetition name (mMM_sSS_eEE[_inc]): {name!r}")
    return Repetition(match[1], int(match[2]), int(match[3]), match[4] is None)


def uiprmd_movement(exercise_id: str) -> str:
    """The UI-PRMD movement (m01..m10) of a built-in exercise; ValueError naming the known ones."""
    if exercise_id not in UIPRMD_MOVEMENTS:
        raise ValueError(
            f"exercise {exercise_id!r} has no UI-PRMD movement; known: "
            + ", ".join(f"{k} ({v})" for k, v in UIPRMD_MOVEMENTS.items())
        )
    return UIPRMD_MOVEMENTS[exercise_id]


def check_root(root: str | Path, correct: bool = True) -> Path:
    """root as a Path, after checking it holds the Kinect and Vicon positions folders."""
    root = Path(root)
    folders = [Path(FOLDERS[correct]) / device / "Positions" for device in ("Kinect", "Vicon")]
    if not all((root / folder).is_dir() for folder in folders):
        raise FileNotFoundError(f"{root}: not a UI-PRMD root (needs '{folders[0]}' and '{folders[1]}' folders)")
    return root


def repetitions(
    root: str | Path,
    movement: str,
    subject: int,
    correct: bool = True,
    devices: tuple[Device, ...] = ("Kinect", "Vicon"),
) -> list[Repetition]:
    """The repetitions of one movement and subject with a positions file for every one of `devices`, by episode.

    A root without the folder of the first device has none (a partial copy of the data set may hold
    only some subjects or only the correct set)."""
    if not re.fullmatch(r"m\d\d", movement):
        raise ValueError(f"UI-PRMD movement must look like 'm01', got {movement!r}")
    folder = Repetition(movement, subject, 0, correct).folder(root, devices[0], "positions")
    if not folder.is_dir():
        return []
    names = (parse_file_name(p.name) for p in folder.iterdir())
    found = {f.repetition for f in names if f is not None and f.kind == "positions"}
    wanted = [r for r in found if r.movement == movement and r.subject == subject and r.correct == correct]
    return sorted(
        (r for r in wanted if all(r.find(root, d, "positions") is not None for d in devices[1:])),
        key=lambda r: r.episode,
    )
