"""Fuzzing the recording readers and the commands that read files: every bad file is one clear line.

Two sources of bad files, for every format (jsonl, keraal, kimore, ntu, uiprmd):
- the corpus in tests/data/fuzz/files: one file per crash found so far (400-digit numbers, 1e300,
  10^5-deep JSON, (0, 0, 0) joints, a truncated .gz ...), each with the words its error must say;
- mutants of a small valid recording of the format (seeded, so a failure is reproducible from its
  name): tokens swapped for evil ones, lines cut, dropped, doubled or shuffled, bytes flipped,
  delimiters changed, gzip wrapping, JSON fields given values of the wrong type.

Each input must either read or raise one `RecordingError` naming the file, within a time limit, with no
warning; through `kinescore convert|analyze|filter|report` it must exit 0, or 2 with one line on stderr.
`make test` runs a fast subset; `make fuzz` (KINESCORE_FUZZ=full) runs >= 1000 mutants per format.
"""

from __future__ import annotations

import contextlib
import gzip
import io
import json
import os
import random
import signal
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinescore.cli import main
from kinescore.sensors import Recording, RecordingError, read_recording, write_jsonl

pytestmark = pytest.mark.fuzz

DATA = Path(__file__).parent / "data"
FUZZ = DATA / "fuzz"
CORPUS = FUZZ / "files"
FULL = os.environ.get("KINESCORE_FUZZ") == "full"
# `make fuzz` sums the lines every check appends here into the figures of docs/security.md.
REPORT = os.environ.get("KINESCORE_FUZZ_REPORT")
MUTANTS_PER_FORMAT = 1000 if FULL else 40
# Every mutant also goes through one command (in turn); in the fast subset only every fourth one.
CLI_EVERY = 1 if FULL else 4
HYPOTHESIS_EXAMPLES = 500 if FULL else 30
TIME_LIMIT_S = 10.0  # per input: a reader that takes longer on a 12-frame file hangs
SEED_FRAMES = 12
FORMATS = ("jsonl", "keraal", "kimore", "ntu", "uiprmd")
SUFFIX = {"jsonl": ".jsonl", "keraal": ".txt", "kimore": ".csv", "ntu": ".skeleton", "uiprmd": ".txt"}
COMMANDS = ("convert", "analyze", "filter", "report")
EVIL_TOKENS: list[str] = json.loads((FUZZ / "evil_tokens.json").read_text(encoding="utf-8"))
EVIL_VALUES: list = json.loads((FUZZ / "evil_values.json").read_text(encoding="utf-8"))


class Hang(Exception):
    """An input took longer than TIME_LIMIT_S."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    def expire(signum, frame):  # noqa: ARG001 - the signal handler's signature
        raise Hang(f"over {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@dataclass
class Tally:
    """What a fuzz run saw; the assertions need every failure, the report the counts."""

    inputs: int = 0
    read: int = 0
    refused: int = 0
    failures: list[str] = field(default_factory=list)
    hangs: list[str] = field(default_factory=list)

    def check(self, what: str) -> None:
        report = f"{what}: {self.inputs} inputs, {self.read} read, {self.refused} refused, "
        report += f"{len(self.failures)} tracebacks, {len(self.hangs)} hangs"
        if REPORT:
            figures = {"inputs": self.inputs, "tracebacks": len(self.failures), "hangs": len(self.hangs)}
            with open(REPORT, "a", encoding="utf-8") as file:
                file.write(json.dumps({"what": what, **figures}) + "\n")
        assert not self.hangs, f"{report}\n" + "\n".join(self.hangs[:10])
        assert not self.failures, f"{report}\n" + "\n".join(self.failures[:10])


def read_once(path: Path, format_name: str | None, tally: Tally) -> Recording | RecordingError | None:
    """read_recording under the rules: a Recording, or a RecordingError naming the file; nothing else."""
    tally.inputs += 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with time_limit(TIME_LIMIT_S):
                recording = read_recording(path, format_name)
        except Hang as exc:
            tally.hangs.append(f"{path.name} ({format_name}): {exc}")
            return None
        except RecordingError as exc:
            tally.refused += 1
            problem = _message_problem(str(exc), path)
            if problem:
                tally.failures.append(f"{path.name} ({format_name}): {problem}: {exc}")
            return exc
        except Exception as exc:  # what the fuzz is for: the traceback a user would have seen
            tally.failures.append(f"{path.name} ({format_name}): {type(exc).__name__}: {str(exc)[:200]}")
            return None
    tally.read += 1
    if caught:
        tally.failures.append(f"{path.name} ({format_name}): warning {caught[0].message}")
    return recording


def _message_problem(message: str, path: Path) -> str | None:
    if "np." in message or "array(" in message:
        return "a numpy repr in the message"
    if "\n" in message:
        return "more than one line"
    if len(message) > 600:
        return f"a message of {len(message)} characters"
    # A UI-PRMD repetition's error may name its angles file, in the sibling folder.
    folder = path.parent.parent if path.parent.name == "Positions" else path.parent
    if not message.startswith(str(folder)):
        return "the message does not start with the file"
    return None


def run_command(command: str, path: Path, format_name: str | None, out: Path, tally: Tally) -> int | None:
    """One `kinescore` command in-process: exit 0, or 2 with one line on stderr; never an exception."""
    argv = {
        "convert": ["convert", str(path), "--out", str(out / "out.jsonl")],
        "analyze": ["analyze", str(path), "--exercise", "deep_squat"],
        "filter": ["filter", str(path), "--out", str(out / "out.csv")],
        "report": ["report", str(path), "--exercise", "deep_squat", "--out", str(out / "report.html")],
    }[command] + (["--format", format_name] if format_name else [])
    stdout, stderr = io.StringIO(), io.StringIO()
    tally.inputs += 1
    name = f"kinescore {command} {path.name} ({format_name})"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with time_limit(TIME_LIMIT_S), contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
                code = main(argv)
        except Hang as exc:
            tally.hangs.append(f"{name}: {exc}")
            return None
        except BaseException as exc:  # noqa: BLE001 - SystemExit too: argparse is given good arguments
            tally.failures.append(f"{name}: {type(exc).__name__}: {str(exc)[:200]}")
            return None
    if caught:
        tally.failures.append(f"{name}: warning {caught[0].message}")
    lines = stderr.getvalue().splitlines()
    if code == 0:
        tally.read += 1
    elif code == 2 and len(lines) == 1 and lines[0].startswith(f"kinescore {command}: error: "):
        tally.refused += 1
        problem = _message_problem(lines[0].removeprefix(f"kinescore {command}: error: "), path)
        if problem:
            tally.failures.append(f"{name}: {problem}: {lines[0]}")
    else:
        tally.failures.append(f"{name}: exit {code}, stderr {stderr.getvalue()[:300]!r}")
    return code


# ------------------------------------------------------------------------------------------ corpus


def corpus_files() -> list[tuple[str, str]]:
    expected = json.loads((CORPUS / "EXPECTED.json").read_text())
    return sorted(expected.items())


@pytest.mark.parametrize(("relative", "words"), corpus_files(), ids=[r for r, _ in corpus_files()])
def test_corpus_file_is_refused_with_a_clear_line(relative: str, words: str, tmp_path: Path) -> None:
    path = CORPUS / relative
    format_name = relative.split("/")[0]
    tally = Tally()
    outcome = read_once(path, format_name, tally)
    read_once(path, None, tally)  # detection may refuse it earlier, or find the format it is really in
    codes = [run_command(command, path, format_name, tmp_path, tally) for command in COMMANDS]
    tally.check(relative)
    assert isinstance(outcome, RecordingError), f"{relative} was read"
    assert words in str(outcome), str(outcome)
    assert codes == [2] * len(COMMANDS)


def test_every_corpus_file_is_listed_with_its_words() -> None:
    listed = {relative for relative, _ in corpus_files()}
    on_disk = {str(p.relative_to(CORPUS)) for p in CORPUS.rglob("*") if p.is_file() and p.name != "EXPECTED.json"}
    angles = {p for p in on_disk if "/Angles/" in p}  # a UI-PRMD positions file's partner, not an input
    assert on_disk - angles == listed


# ------------------------------------------------------------------------------------------ mutants


def seed_texts() -> dict[str, str]:
    """A small valid recording per format (UI-PRMD: its positions file; the angles file is beside it)."""
    sensors, uiprmd = DATA / "sensors", DATA / "uiprmd" / "Segmented Movements" / "Kinect"
    keraal = sensors / "G3-Kinect-ELK-P1T1-Unknown-C-0.txt"
    frames = read_recording(keraal).frames[:SEED_FRAMES]
    ntu_lines = (sensors / "ntu_from_keraal.skeleton").read_text().splitlines()
    end = 1
    for _ in range(SEED_FRAMES):  # a frame: its body count, then per body a body line, 25, 25 joint lines
        end += 1 + int(ntu_lines[end]) * 27
    ntu = [str(SEED_FRAMES), *ntu_lines[1:end]]
    positions = gzip.decompress((uiprmd / "Positions" / "m01_s01_e01_positions.txt.gz").read_bytes()).decode()
    return {
        "jsonl": _jsonl_text(Recording(frames, rate_hz=30.0)),
        "keraal": "\n".join(keraal.read_text().splitlines()[:SEED_FRAMES]) + "\n",
        "kimore": "\n".join(
            (sensors / "kimore_JointPosition_from_keraal.csv").read_text().splitlines()[: SEED_FRAMES + 2]
        )
        + "\n",
        "ntu": "\n".join(ntu) + "\n",
        "uiprmd": "\n".join(positions.splitlines()[:SEED_FRAMES]) + "\n",
    }


def _jsonl_text(recording: Recording) -> str:
    with tempfile.TemporaryDirectory() as folder:  # write_jsonl writes a file
        return write_jsonl(recording, Path(folder) / "seed.jsonl").read_text()


def uiprmd_angles_text() -> str:
    angles = DATA / "uiprmd" / "Segmented Movements" / "Kinect" / "Angles" / "m01_s01_e01_angles.txt.gz"
    return "\n".join(gzip.decompress(angles.read_bytes()).decode().splitlines()[:SEED_FRAMES]) + "\n"


Mutator = Callable[[str, random.Random], str | bytes]


def _tokens(text: str) -> list[tuple[int, int]]:
    """(start, end) of every number-like token."""
    spans, start = [], None
    for i, ch in enumerate(text + " "):
        numeric = ch.isdigit() or ch in ".-+eE"
        if numeric and start is None:
            start = i
        elif not numeric and start is not None:
            spans.append((start, i))
            start = None
    return spans


def swap_token(text: str, rnd: random.Random) -> str:
    spans = _tokens(text)
    if not spans:
        return text
    for _ in range(rnd.randint(1, 3)):
        a, b = rnd.choice(spans)
        text = text[:a] + rnd.choice(EVIL_TOKENS) + text[b:]
        spans = _tokens(text) or [(0, 0)]
    return text


def zero_joint(text: str, rnd: random.Random) -> str:
    spans = _tokens(text)
    if len(spans) < 3:
        return text
    i = rnd.randrange(len(spans) - 2)
    for a, b in reversed(spans[i : i + 3]):
        text = text[:a] + "0" + text[b:]
    return text


def lines_edit(text: str, rnd: random.Random) -> str:
    lines = text.splitlines()
    if not lines:
        return text
    i = rnd.randrange(len(lines))
    kind = rnd.randrange(6)
    if kind == 0:
        del lines[i]
    elif kind == 1:
        lines.insert(i, lines[rnd.randrange(len(lines))])
    elif kind == 2:
        rnd.shuffle(lines)
    elif kind == 3:
        lines[i] = lines[i][: rnd.randrange(len(lines[i]) + 1)]
    elif kind == 4:
        lines = lines[: rnd.randrange(len(lines) + 1)]
    else:
        lines[i] = rnd.choice(["", " ", "\t", "#", "{}", ",", "1", "25", "0 0 0"])
    return "\n".join(lines) + "\n"


def field_edit(text: str, rnd: random.Random) -> str:
    lines = text.splitlines()
    i = rnd.randrange(len(lines))
    delimiter = "," if "," in lines[i] else " "
    fields = lines[i].split(delimiter)
    kind = rnd.randrange(3)
    j = rnd.randrange(len(fields))
    if kind == 0:
        del fields[j]
    elif kind == 1:
        fields.insert(j, rnd.choice(EVIL_TOKENS))
    else:
        delimiter = rnd.choice([",", " ", "\t", ";", ", "])
    lines[i] = delimiter.join(fields)
    return "\n".join(lines) + "\n"


def bytes_edit(text: str, rnd: random.Random) -> bytes:
    data = bytearray(text.encode())
    kind = rnd.randrange(4)
    if kind == 0:
        for _ in range(rnd.randint(1, 8)):
            data[rnd.randrange(len(data))] = rnd.randrange(256)
    elif kind == 1:
        data = data[: rnd.randrange(len(data) + 1)]
    elif kind == 2:
        at = rnd.randrange(len(data))
        data[at:at] = bytes(rnd.randrange(256) for _ in range(rnd.randint(1, 64)))
    else:
        data = bytearray(rnd.choice([b"", b"\n\n", b"\x00" * 64, b"\xef\xbb\xbf", b"\r\n" * 3])) + data
    return bytes(data)


def whole_file(text: str, rnd: random.Random) -> str | bytes:
    kind = rnd.randrange(6)
    if kind == 0:
        return text.replace("\n", "\r\n")
    if kind == 1:
        return "\ufeff" + text
    if kind == 2:
        return rnd.choice(list(seed_text_cache().values()))  # another format's content
    if kind == 3:
        return "\n".join(" ".join("0" for _ in line.split()) for line in text.splitlines())
    if kind == 4:
        return "[" * rnd.choice([10, 2000, 100000])
    return text * rnd.randint(2, 3)


def json_edit(text: str, rnd: random.Random) -> str:
    """A JSONL frame (or its header) with one field given a value of the wrong kind."""
    lines = text.splitlines()
    i = rnd.randrange(len(lines))
    obj = json.loads(lines[i])
    value = rnd.choice(EVIL_VALUES)
    if "joints" in obj and rnd.random() < 0.7:
        target = rnd.choice(["joints", "tracking"])
        name = rnd.choice(list(obj[target]) or ["SpineBase"])
        if target == "joints" and rnd.random() < 0.5 and name in obj["joints"]:
            obj["joints"][name][rnd.randrange(3)] = value
        else:
            obj[target][name if rnd.random() < 0.9 else name.lower()] = value
    else:
        obj[rnd.choice([*obj, "extra", "unknown"])] = value
    lines[i] = json.dumps(obj)
    return "\n".join(lines) + "\n"


MUTATORS: dict[str, Mutator] = {
    "token": swap_token,
    "zero": zero_joint,
    "lines": lines_edit,
    "fields": field_edit,
    "bytes": bytes_edit,
    "file": whole_file,
    "json": json_edit,
}


_SEEDS: dict[str, str] = {}


def seed_text_cache() -> dict[str, str]:
    if not _SEEDS:
        _SEEDS.update(seed_texts())
    return _SEEDS


def mutants(format_name: str, count: int, seed: int) -> Iterator[tuple[str, str | bytes]]:
    """`count` (name, content) mutants of the format's seed; the name says how it was made."""
    text = seed_text_cache()[format_name]
    rnd = random.Random(f"{format_name}-{seed}")
    names = [name for name in MUTATORS if name != "json" or format_name == "jsonl"]
    for index in range(count):
        chosen = [rnd.choice(names) for _ in range(rnd.randint(1, 3))]
        content: str | bytes = text
        for name in chosen:
            if isinstance(content, bytes):
                content = content.decode("utf-8", "replace")
            try:
                content = MUTATORS[name](content, rnd)
            except (ValueError, IndexError, KeyError, TypeError, AttributeError, RecursionError):
                continue  # a mutator that cannot apply to what an earlier one left
        yield f"{index:04d}-{'+'.join(chosen)}", content


def write_input(folder: Path, format_name: str, name: str, content: str | bytes, rnd: random.Random) -> Path:
    data = content if isinstance(content, bytes) else content.encode("utf-8", "surrogatepass")
    compress = rnd.random() < 0.1
    if format_name == "uiprmd":  # mXX_sYY_eZZ_positions.txt beside Angles/ (sometimes it is the angles file)
        repetition = folder / name.split("-")[0] / "Kinect"
        positions = repetition / "Positions" / "m01_s01_e01_positions.txt"
        angles = repetition / "Angles" / "m01_s01_e01_angles.txt"
        positions.parent.mkdir(parents=True, exist_ok=True)
        angles.parent.mkdir(parents=True, exist_ok=True)
        mutate_angles = rnd.random() < 0.3
        positions.write_bytes(seed_text_cache()["uiprmd"].encode() if mutate_angles else data)
        angles.write_bytes(data if mutate_angles else uiprmd_angles_text().encode())
        return positions
    path = folder / f"{format_name}-{name}{SUFFIX[format_name]}"
    if compress:
        path = path.with_name(path.name + ".gz")
        data = gzip.compress(data, mtime=0)
        if rnd.random() < 0.3:
            data = data[: rnd.randrange(len(data))]
    path.write_bytes(data)
    return path


def test_seeds_are_valid_recordings(tmp_path: Path) -> None:
    """The mutants start from files that read (else the fuzz would only test the first check)."""
    tally = Tally()
    for format_name in FORMATS:
        path = write_input(tmp_path, format_name, "0000-seed", seed_text_cache()[format_name], random.Random(0))
        for given_format in (format_name, None):
            recording = read_once(path, given_format, tally)
            assert isinstance(recording, Recording), recording
            assert len(recording) == SEED_FRAMES


@pytest.mark.parametrize("format_name", FORMATS)
def test_mutants_are_read_or_refused_in_one_line(format_name: str, tmp_path: Path) -> None:
    tally = Tally()
    rnd = random.Random(format_name)
    out = tmp_path / "out"
    out.mkdir()
    started = time.perf_counter()
    for index, (name, content) in enumerate(mutants(format_name, MUTANTS_PER_FORMAT, seed=1)):
        path = write_input(tmp_path, format_name, name, content, rnd)
        given_format = format_name if index % 2 else None
        read_once(path, given_format, tally)
        if index % CLI_EVERY == 0:
            run_command(COMMANDS[(index // CLI_EVERY) % len(COMMANDS)], path, given_format, out, tally)
    tally.check(f"{format_name} mutants ({time.perf_counter() - started:.1f} s)")
    assert tally.refused > 0  # the mutants do break files


# ------------------------------------------------------------------------------------------ hypothesis

_number_text = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers().map(str),
    st.sampled_from(EVIL_TOKENS),
    st.text(alphabet="0123456789.-+eEinfa", max_size=12),
)


@st.composite
def table_text(draw: st.DrawFn, columns: int, delimiter: str) -> str:
    """A table of about the right width, of numbers and evil tokens."""
    rows = draw(st.integers(min_value=0, max_value=4))
    lines = []
    for _ in range(rows):
        width = draw(st.sampled_from([columns, columns, columns - 1, columns + 1, 0]))
        lines.append(delimiter.join(draw(st.lists(_number_text, min_size=width, max_size=width))))
    return "\n".join(lines) + "\n"


_json_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=False) | st.integers() | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=12), children, max_size=4),
    max_leaves=12,
)
_joint_names = st.sampled_from(["SpineBase", "SpineMid", "Head", "HandTipLeft", "spinebase", "", "t"])


@st.composite
def jsonl_text(draw: st.DrawFn) -> str:
    lines = []
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        frame = {
            "t": draw(st.floats(allow_nan=False) | st.integers() | _json_values),
            "joints": draw(
                st.dictionaries(_joint_names, st.lists(st.floats(allow_nan=False) | _json_values, max_size=4))
            ),
        }
        if draw(st.booleans()):
            frame["tracking"] = draw(st.dictionaries(_joint_names, _json_values))
        lines.append(json.dumps(draw(st.sampled_from([frame, frame, draw(_json_values)]))))
    return "\n".join(lines) + "\n"


_FUZZ_SETTINGS = settings(
    max_examples=HYPOTHESIS_EXAMPLES,
    deadline=None,  # time_limit is the per-input bound; hypothesis' deadline would flake on a shared machine
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=True,
)


@_FUZZ_SETTINGS
@given(
    st.one_of(
        jsonl_text().map(lambda text: ("jsonl", text)),
        table_text(175, " ").map(lambda text: ("keraal", text)),
        table_text(100, ",").map(lambda text: ("kimore", text)),
        table_text(66, ",").map(lambda text: ("uiprmd", text)),
        table_text(12, " ").map(lambda text: ("ntu", "1\n1\n1 0 1 1 1 1 0 0 0 2\n25\n" + text)),
    )
)
def test_generated_files_are_read_or_refused(tmp_path_factory: pytest.TempPathFactory, case: tuple[str, str]) -> None:
    format_name, text = case
    folder = tmp_path_factory.mktemp("hypothesis", numbered=True)
    path = write_input(folder, format_name, "0000-hypothesis", text, random.Random(1))
    tally = Tally()
    read_once(path, format_name, tally)
    read_once(path, None, tally)
    tally.check(f"{format_name} generated")
