"""Find the rosbag2 recordings under the survey's arguments, name them, fingerprint them.

A directory is a bag when it holds ``metadata.yaml`` or a storage file (``*.mcap``,
``*.db3``); a bag without metadata is still listed so that it is reported, not silently
skipped. Bag directories are not searched further. A bag's name is its path from the given
argument's own name (``fleet/truck01/day2``), written with ``__`` for ``/`` in file names; a
repeated name gets ``_2``, ``_3`` ... in argument order.

A bag's fingerprint (:func:`fingerprint`) is a hash of the names, sizes and modification times
of its files together with the survey's settings: a rerun skips a bag whose fingerprint is the
one recorded with its result.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

#: Files that make a directory a rosbag2.
_METADATA = "metadata.yaml"
_STORAGE_SUFFIXES = (".mcap", ".db3")


def is_bag(path: Path) -> bool:
    """Whether directory ``path`` holds a rosbag2 (metadata or a storage file)."""
    if (path / _METADATA).is_file():
        return True
    return any(p.suffix in _STORAGE_SUFFIXES and p.is_file() for p in path.iterdir())


def _walk(path: Path) -> Iterator[Path]:
    if is_bag(path):
        yield path
        return
    for child in sorted(p for p in path.iterdir() if p.is_dir()):
        yield from _walk(child)


def find_bags(inputs: Sequence[str | Path]) -> list[tuple[str, Path]]:
    """``(name, bag directory)`` of every bag under ``inputs``, in argument then path order.

    ``ValueError`` for an argument that is not a directory.
    """
    found: list[tuple[str, Path]] = []
    names: set[str] = set()
    for arg in inputs:
        root = Path(arg)
        if not root.is_dir():
            raise ValueError(f"{root} is not a directory (a rosbag2 or a folder of them)")
        base = root.resolve().name or "bag"
        for bag in _walk(root):
            relative = bag.relative_to(root).parts
            name = unique("__".join((base, *relative)), names)
            names.add(name)
            found.append((name, bag))
    return found


def unique(name: str, taken: Iterable[str]) -> str:
    """``name``, or ``name_2``, ``name_3`` ... whichever is not in ``taken``."""
    taken = set(taken)
    candidate, k = name, 1
    while candidate in taken:
        k += 1
        candidate = f"{name}_{k}"
    return candidate


def fingerprint(bag: str | Path, settings: Mapping[str, Any]) -> str:
    """Hash of the bag's files (relative name, size, mtime) and of ``settings`` (JSON-able)."""
    root = Path(bag)
    files = []
    for dirpath, _, filenames in os.walk(root):
        for filename in filenames:
            path = Path(dirpath, filename)
            stat = path.stat()
            files.append((str(path.relative_to(root)), stat.st_size, stat.st_mtime_ns))
    text = json.dumps({"files": sorted(files), "settings": settings}, sort_keys=True,
                      default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
