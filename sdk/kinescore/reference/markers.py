"""Read UI-PRMD Vicon marker positions and handle marker gaps.

A UI-PRMD Vicon positions file (``mMM_sSS_eEE_positions[_inc].txt[.gz]``) has one row per frame
(100 Hz) and 117 comma-separated columns: the 39 Plug-in Gait markers of `VICON_MARKERS`, each as
x, y, z in millimetres, lab frame, z up. `read_vicon_markers` returns them in metres as an
(n_frames, 39, 3) array.

Gap policy: a marker that reads exactly (0, 0, 0) in a frame is missing (that is how the export
writes an occluded marker) and becomes NaN. `fill_gaps` then fills each run of missing frames
that is at most `max_gap_s` long (default 0.1 s = 10 frames at 100 Hz) and has valid samples on
both sides, by a cubic spline through the marker's valid samples (scipy `CubicSpline`; linear
interpolation when fewer than 4 valid samples exist). Longer gaps, and gaps touching the start or
end of the trial (nothing to interpolate between), stay NaN: the joint centres that need that
marker are then NaN in those frames, and later steps leave those frames out.
"""

from __future__ import annotations

import gzip
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from kinescore.sensors.frame import RecordingError

VICON_RATE_HZ = 100.0
DEFAULT_MAX_GAP_S = 0.1

# Plug-in Gait full-body marker order of the UI-PRMD export (see docs/reference.md).
VICON_MARKERS: tuple[str, ...] = (
    "LFHD", "RFHD", "LBHD", "RBHD", "C7", "T10", "CLAV", "STRN", "RBAK",
    "LSHO", "LUPA", "LELB", "LFRM", "LWRA", "LWRB", "LFIN",
    "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN",
    "LASI", "RASI", "LPSI", "RPSI",
    "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE",
    "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE",
)  # fmt: skip
MARKER_INDEX: dict[str, int] = {name: i for i, name in enumerate(VICON_MARKERS)}
N_MARKERS = len(VICON_MARKERS)
N_COLUMNS = 3 * N_MARKERS


class MarkerFileError(RecordingError):
    """A Vicon marker file that cannot be read: names the file, the line (1-based) and the problem."""


@dataclass(frozen=True, eq=False)
class MarkerTrial:
    """Marker positions of one trial.

    positions: (n_frames, 39, 3) metres, lab frame (z up), NaN where a marker is missing.
    rate_hz: sampling rate. missing: (n_frames, 39) bool, True where the file had no position
    (before any gap filling), so a filled sample can still be told from a measured one.
    """

    positions: np.ndarray
    rate_hz: float
    missing: np.ndarray
    source: str = ""

    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.n_frames) / self.rate_hz

    def marker(self, name: str) -> np.ndarray:
        """(n_frames, 3) trajectory of one marker by its Plug-in Gait name."""
        try:
            return self.positions[:, MARKER_INDEX[name]]
        except KeyError:
            raise KeyError(f"unknown marker {name!r}; known: {', '.join(VICON_MARKERS)}") from None


def _read_text(path: Path) -> str:
    try:
        if path.suffix == ".gz":
            with gzip.open(path, "rt", encoding="ascii") as handle:
                return handle.read()
        return path.read_text(encoding="ascii")
    except FileNotFoundError:
        raise MarkerFileError(str(path), "no such file") from None
    except (OSError, UnicodeDecodeError, EOFError) as exc:
        raise MarkerFileError(str(path), f"cannot read the file as (gzipped) ASCII text: {exc}") from None


def parse_vicon_markers(text: str, source: str = "<text>") -> np.ndarray:
    """Parse the text of a UI-PRMD Vicon positions file -> (n, 39, 3) metres, NaN for (0, 0, 0) markers."""
    rows: list[list[float]] = []
    for line_no, line in enumerate(io.StringIO(text), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        fields = stripped.split(",")
        if len(fields) != N_COLUMNS:
            raise MarkerFileError(
                source, f"expected {N_COLUMNS} comma-separated columns (39 markers x 3), got {len(fields)}", line_no
            )
        values: list[float] = []
        for col, field in enumerate(fields, start=1):
            try:
                value = float(field)
            except ValueError:
                raise MarkerFileError(
                    source, f"column {col} ({_column_name(col)}) is not a number: {field.strip()!r}", line_no
                ) from None
            if not np.isfinite(value):
                raise MarkerFileError(source, f"column {col} ({_column_name(col)}) is {field.strip()!r}", line_no)
            values.append(value)
        rows.append(values)
    if not rows:
        raise MarkerFileError(source, "the file holds no frames")
    positions = np.asarray(rows, dtype=float).reshape(-1, N_MARKERS, 3) / 1000.0
    positions[(positions == 0.0).all(axis=2)] = np.nan
    return positions


def _column_name(col: int) -> str:
    marker, axis = divmod(col - 1, 3)
    return f"{VICON_MARKERS[marker]}.{'xyz'[axis]}"


def fill_gaps(positions: np.ndarray, rate_hz: float, max_gap_s: float = DEFAULT_MAX_GAP_S) -> np.ndarray:
    """Fill interior runs of NaN frames no longer than `max_gap_s`, per marker, by a cubic spline.

    positions: (n, m, 3). Returns a new array; longer gaps and gaps at the ends stay NaN.
    """
    filled = np.array(positions, dtype=float, copy=True)
    n_frames = filled.shape[0]
    max_gap = int(np.floor(max_gap_s * rate_hz + 1e-9))
    frames = np.arange(n_frames)
    for marker in range(filled.shape[1]):
        valid = np.isfinite(filled[:, marker]).all(axis=1)
        if valid.all() or valid.sum() < 2:
            continue
        fill_frames = _short_interior_gaps(valid, max_gap)
        if fill_frames.size == 0:
            continue
        known_t, known_p = frames[valid], filled[valid, marker]
        if known_t.size >= 4:
            filled[fill_frames, marker] = CubicSpline(known_t, known_p, axis=0)(fill_frames)
        else:
            for axis in range(3):
                filled[fill_frames, marker, axis] = np.interp(fill_frames, known_t, known_p[:, axis])
    return filled


def _short_interior_gaps(valid: np.ndarray, max_gap: int) -> np.ndarray:
    """Frame indices of runs of invalid frames with valid frames on both sides and length <= max_gap."""
    edges = np.diff(np.concatenate(([1], valid.astype(np.int8), [1])))
    starts = np.flatnonzero(edges == -1)
    stops = np.flatnonzero(edges == 1)
    keep = [
        np.arange(a, b) for a, b in zip(starts, stops, strict=True) if a > 0 and b < valid.size and b - a <= max_gap
    ]
    return np.concatenate(keep) if keep else np.zeros(0, dtype=np.intp)


def read_vicon_markers(
    path: str | Path, rate_hz: float = VICON_RATE_HZ, max_gap_s: float | None = DEFAULT_MAX_GAP_S
) -> MarkerTrial:
    """Read a UI-PRMD Vicon positions file (.txt or .txt.gz) and fill short marker gaps.

    max_gap_s=None leaves every gap NaN.
    """
    path = Path(path)
    raw = parse_vicon_markers(_read_text(path), source=str(path))
    missing = ~np.isfinite(raw).all(axis=2)
    positions = raw if max_gap_s is None else fill_gaps(raw, rate_hz, max_gap_s)
    return MarkerTrial(positions=positions, rate_hz=float(rate_hz), missing=missing, source=str(path))
