"""Progress of one or several replays on stderr: a bar on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
from typing import Iterable, TextIO


class Progress:
    """Overall progress of named tasks (``update(name, done, total)``, messages).

    On a TTY one bar line is redrawn; otherwise a line is printed per task every
    ``step`` (fraction) and at its end, so logs stay short.
    """

    def __init__(self, stream: TextIO | None = None, width: int = 30, step: float = 0.25
                 ) -> None:
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.width, self.step = width, step
        self.tasks: dict[str, tuple[int, int]] = {}
        self._printed: dict[str, float] = {}

    def register(self, names: Iterable[str], total: int = 1) -> None:
        """Count tasks not started yet (0 of ``total`` done) in the bar, without output."""
        for name in names:
            self.tasks.setdefault(name, (0, max(total, 1)))

    def update(self, name: str, done: int, total: int) -> None:
        """Record that task ``name`` has done ``done`` of ``total`` messages."""
        self.tasks[name] = (done, max(total, 1))
        if self.tty:
            self._bar()
        else:
            self._line(name, done / max(total, 1))

    def _bar(self) -> None:
        done = sum(d for d, _ in self.tasks.values())
        total = sum(t for _, t in self.tasks.values())
        frac = done / total
        filled = int(round(frac * self.width))
        finished = sum(d >= t for d, t in self.tasks.values())
        self.stream.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {100 * frac:5.1f} % "
                          f"({finished}/{len(self.tasks)} bags)")
        self.stream.flush()

    def _line(self, name: str, frac: float) -> None:
        last = self._printed.get(name, -1.0)
        if frac >= 1.0 and last < 1.0 or frac - last >= self.step:
            self._printed[name] = frac
            self.stream.write(f"{name}: {100 * frac:.0f} %\n")
            self.stream.flush()

    def close(self) -> None:
        """End the bar line."""
        if self.tty and self.tasks:
            self.stream.write("\n")
            self.stream.flush()
