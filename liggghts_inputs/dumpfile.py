"""Minimal streaming reader of a multi-frame LIGGGHTS `dump custom` text file.

Only what this stage needs to check its own output and draw a snapshot; the
coarse-graining stage has its own fast reader. Columns are found by the names of
the `ITEM: ATOMS <names>` header, never by position.
"""
from __future__ import annotations

import gzip
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np


class DumpError(ValueError):
    pass


@dataclass
class Frame:
    timestep: int
    columns: dict[str, np.ndarray]

    @property
    def atom_count(self) -> int:
        return len(next(iter(self.columns.values())))


def _open(path: Path):
    return gzip.open(path, "rt") if path.suffix == ".gz" else open(path)


def read_frames(path: str | Path) -> Iterator[Frame]:
    """Frames one at a time; a truncated or malformed frame raises DumpError naming file and line."""
    path = Path(path)
    with _open(path) as stream:
        line_number = 0

        def next_line(expect: str) -> str:
            nonlocal line_number
            line = stream.readline()
            line_number += 1
            if not line:
                raise DumpError(f"{path}:{line_number}: file ends early, expected {expect}")
            return line

        while True:
            line = stream.readline()
            line_number += 1
            if not line:
                return
            if not line.startswith("ITEM: TIMESTEP"):
                raise DumpError(f"{path}:{line_number}: expected 'ITEM: TIMESTEP', got {line.strip()[:60]!r}")
            try:
                timestep = int(next_line("a timestep"))
                next_line("ITEM: NUMBER OF ATOMS")
                atom_count = int(next_line("an atom count"))
                for _ in range(4):  # ITEM: BOX BOUNDS and its three lines
                    next_line("the box bounds")
            except ValueError as error:
                if isinstance(error, DumpError):
                    raise
                raise DumpError(f"{path}:{line_number}: malformed frame header ({error})") from error
            header = next_line("'ITEM: ATOMS <names>'")
            if not header.startswith("ITEM: ATOMS"):
                raise DumpError(f"{path}:{line_number}: expected 'ITEM: ATOMS', got {header.strip()[:60]!r}")
            names = header.split()[2:]
            first_row = line_number + 1
            rows = [next_line(f"{atom_count} atom rows") for _ in range(atom_count)]
            try:
                values = np.array(" ".join(rows).split(), dtype=float)
                values = values.reshape(atom_count, len(names))
            except ValueError as error:
                raise DumpError(f"{path}:{first_row}-{line_number}: atom rows do not match the "
                                f"{len(names)} columns {names}") from error
            yield Frame(timestep, {name: values[:, k] for k, name in enumerate(names)})


def frame_summary(path: str | Path) -> tuple[list[int], list[int]]:
    """Timesteps and atom counts of every frame (reads the whole file once)."""
    timesteps, counts = [], []
    for frame in read_frames(path):
        timesteps.append(frame.timestep)
        counts.append(frame.atom_count)
    return timesteps, counts


def last_frame(path: str | Path) -> Frame:
    frame = None
    for frame in read_frames(path):
        pass
    if frame is None:
        raise DumpError(f"{path}: no frames")
    return frame
