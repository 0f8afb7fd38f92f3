"""Streaming reader of LIGGGHTS/LAMMPS `dump custom` text files.

A dump is a sequence of frames, each

    ITEM: TIMESTEP
    <int>
    ITEM: NUMBER OF ATOMS
    <int>
    ITEM: BOX BOUNDS <flags>        (3 lines "lo hi", or "lo hi tilt" if triclinic)
    ITEM: ATOMS <column names>
    <one line per atom>

One file may hold many frames (optionally gzipped: `.gz`), or every frame may
be its own file (`dump ... post/dump*.liggghts`): pass a list or a glob.
Frames are yielded one at a time, so memory holds one frame, not the run.
The atom block is parsed in one call of numpy's C text parser; only when that
fails is the block re-scanned line by line to name the bad line.
"""
from __future__ import annotations

import glob as globmodule
import gzip
import itertools
import re
import warnings
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np

#: Per-atom stress columns of the DEM dump.
#: `c_stress[1..6]` is LIGGGHTS `compute stress/atom` (xx, yy, zz, xy, xz, yz),
#: in pressure*volume units and with the sign of -pressure: see fields.py.
STRESS_COLUMNS = tuple(f"c_stress[{k}]" for k in range(1, 7))
#: Per-atom columns that must be positive when read (finite every value is already).
POSITIVE_COLUMNS = ("radius", "mass")


@dataclass
class Frame:
    """One dump frame: timestep, box (3, 2) lo/hi, and the selected columns (float64)."""

    timestep: int
    box: np.ndarray
    columns: dict[str, np.ndarray]
    source: str

    @property
    def n_atoms(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


def _open(path: Path):
    if path.suffix == ".gz":
        return gzip.open(path, "rb")
    return open(path, "rb")


def resolve_paths(source: str | Path | Sequence[str | Path]) -> list[Path]:
    """A file, a glob pattern, or a list of files -> files in frame order.

    Per-frame files are ordered by the integers in their names (LIGGGHTS puts
    the timestep there), so `dump1000` comes after `dump200`.
    """
    if isinstance(source, (str, Path)):
        text = str(source)
        if any(ch in text for ch in "*?["):
            paths = [Path(p) for p in globmodule.glob(text)]
            if not paths:
                raise ValueError(f"dump glob {text!r} matches no file")
        else:
            paths = [Path(text)]
    else:
        paths = [Path(p) for p in source]
        if not paths:
            raise ValueError("empty list of dump files")
    for p in paths:
        if not p.is_file():
            raise ValueError(f"dump file {p} does not exist")

    def natural_key(p: Path):
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name)]

    return sorted(paths, key=natural_key) if len(paths) > 1 else paths


class _LineReader:
    """Binary line reader that knows the (1-based) number of the last line read."""

    def __init__(self, handle, name: str):
        self.handle = handle
        self.name = name
        self.line_number = 0

    def readline(self) -> bytes:
        line = self.handle.readline()
        if line:
            self.line_number += 1
        return line

    def read_lines(self, count: int) -> list[bytes]:
        lines = list(itertools.islice(self.handle, count))
        self.line_number += len(lines)
        return lines

    def error(self, message: str, line_number: int | None = None) -> ValueError:
        line = self.line_number if line_number is None else line_number
        return ValueError(f"{self.name}:{line}: {message}")


def _expect_item(reader: _LineReader, item: str) -> str:
    """Read the next line, which must start with `ITEM: <item>`; return the rest."""
    line = reader.readline()
    if not line:
        raise reader.error(f"file ended where 'ITEM: {item}' was expected (truncated dump)",
                           reader.line_number + 1)
    text = line.decode(errors="replace").strip()
    prefix = f"ITEM: {item}"
    if not text.startswith(prefix):
        raise reader.error(f"expected {prefix!r}, found {text[:60]!r}")
    return text[len(prefix):].strip()


def _read_int(reader: _LineReader, what: str) -> int:
    line = reader.readline()
    if not line:
        raise reader.error(f"file ended where the {what} was expected (truncated dump)",
                           reader.line_number + 1)
    try:
        return int(line.split()[0])
    except (ValueError, IndexError):
        raise reader.error(f"{what} is not an integer: {line.decode(errors='replace').strip()!r}")


def _parse_block(reader: _LineReader, lines: list[bytes], n_columns: int,
                 first_line: int) -> np.ndarray:
    """Parse atom lines into an (n, n_columns) float array, or name the bad line."""
    with warnings.catch_warnings():
        # numpy warns (DeprecationWarning) and stops early on a bad token.
        warnings.simplefilter("error")
        try:
            values = np.fromstring(b"".join(lines), sep=" ")
        except (ValueError, DeprecationWarning):
            values = None
    if values is not None and values.size == len(lines) * n_columns and np.isfinite(values).all():
        return values.reshape(len(lines), n_columns)
    for k, line in enumerate(lines):
        tokens = line.split()
        if len(tokens) != n_columns:
            raise reader.error(f"atom line has {len(tokens)} values, the ATOMS header names "
                               f"{n_columns}", first_line + k)
        try:
            row = [float(t) for t in tokens]
        except ValueError:
            raise reader.error(f"atom line is not numeric: {line.decode(errors='replace').strip()[:80]!r}",
                               first_line + k)
        if not all(np.isfinite(row)):
            raise reader.error("atom line holds a non-finite value (nan/inf: the DEM blew up?)",
                               first_line + k)
    raise reader.error("could not parse the atom block", first_line)


def _frames_of_file(path: Path, wanted: Sequence[str] | None, keep) -> Iterator[Frame]:
    """Frames of one file; frames whose timestep `keep` rejects are skipped unparsed."""
    name = str(path)
    with _open(path) as handle:
        reader = _LineReader(handle, name)
        try:
            yield from _frames_of_reader(reader, wanted, keep)
        except (EOFError, OSError, zlib.error) as error:  # corrupt or cut gzip stream
            raise reader.error(f"unreadable dump ({error})", reader.line_number + 1) from error


def _frames_of_reader(reader: _LineReader, wanted, keep) -> Iterator[Frame]:
    handle = reader.handle
    name = reader.name
    while True:
        if not handle.peek(1):
            return  # clean end of file: the dump is complete
        _expect_item(reader, "TIMESTEP")
        timestep = _read_int(reader, "timestep")
        _expect_item(reader, "NUMBER OF ATOMS")
        n_atoms = _read_int(reader, "number of atoms")
        if n_atoms < 0:
            raise reader.error(f"negative number of atoms {n_atoms}")
        _expect_item(reader, "BOX BOUNDS")
        box = np.empty((3, 2))
        for axis in range(3):
            line = reader.readline()
            if len(line.split()) < 2:
                raise reader.error("box bounds line is not 'lo hi' (truncated dump?)",
                                   reader.line_number + (0 if line else 1))
            try:
                box[axis] = [float(t) for t in line.split()[:2]]
            except ValueError:
                raise reader.error("box bounds line is not 'lo hi': "
                                   f"{line.decode(errors='replace').strip()!r}")
        names = _expect_item(reader, "ATOMS").split()
        if not names:
            raise reader.error("'ITEM: ATOMS' names no columns")
        if wanted is not None:
            missing = [c for c in wanted if c not in names]
            if missing:
                raise reader.error(f"dump has no column(s) {missing}; it has {names}")
        first_atom_line = reader.line_number + 1
        lines = reader.read_lines(n_atoms)
        if len(lines) < n_atoms:
            raise reader.error(f"truncated dump: timestep {timestep} announces {n_atoms} atoms, "
                               f"the file ends after {len(lines)}", reader.line_number + 1)
        if not keep(timestep):
            continue
        if n_atoms == 0:  # an empty frame in a time average would dilute every field
            raise reader.error(f"frame of timestep {timestep} has no atoms")
        table = _parse_block(reader, lines, len(names), first_atom_line)
        selected = names if wanted is None else list(wanted)
        columns = {c: np.ascontiguousarray(table[:, names.index(c)]) for c in selected}
        for name in POSITIVE_COLUMNS:
            bad = np.flatnonzero(columns[name] <= 0) if name in columns else ()
            if len(bad):
                raise reader.error(f"atom {int(bad[0])} of timestep {timestep} has {name} {columns[name][bad[0]]:.6g}: "
                                   f"every atom's {name} must be positive", first_atom_line + int(bad[0]))
        yield Frame(timestep=timestep, box=box, columns=columns, source=name)


def iter_frames(source: str | Path | Sequence[str | Path],
                columns: Iterable[str] | None = None,
                timestep_range: tuple[int | None, int | None] | None = None) -> Iterator[Frame]:
    """Yield the frames of a dump (file, .gz file, glob or list of per-frame files).

    `columns`: names to keep (ValueError naming the file and line if absent);
    None keeps all. `timestep_range`: inclusive (first, last) timesteps to keep
    (None for open ends). Frames must come in increasing timestep order.
    """
    wanted = list(columns) if columns is not None else None
    first, last = timestep_range if timestep_range is not None else (None, None)

    def keep(timestep: int) -> bool:
        return (first is None or timestep >= first) and (last is None or timestep <= last)

    previous = None
    for path in resolve_paths(source):
        for frame in _frames_of_file(path, wanted, keep):
            if previous is not None and frame.timestep <= previous:
                raise ValueError(f"{frame.source}: timestep {frame.timestep} does not follow "
                                 f"{previous}: frames out of order or repeated")
            previous = frame.timestep
            yield frame


def write_dump(path: str | Path, timestep: int, box: np.ndarray, columns: dict[str, np.ndarray],
               append: bool = False) -> None:
    """Write one frame in `dump custom` format (for tests, benchmarks, conversions)."""
    path = Path(path)
    names = list(columns)
    table = np.column_stack([np.asarray(columns[c], dtype=float) for c in names])
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "at" if append else "wt") as out:
        out.write(f"ITEM: TIMESTEP\n{int(timestep)}\nITEM: NUMBER OF ATOMS\n{len(table)}\n")
        out.write("ITEM: BOX BOUNDS pp pp pp\n")
        for lo, hi in np.asarray(box, dtype=float):
            out.write(f"{lo:.16g} {hi:.16g}\n")
        out.write("ITEM: ATOMS " + " ".join(names) + "\n")
        np.savetxt(out, table, fmt="%.10g")
