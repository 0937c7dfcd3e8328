"""Progress of long runs on stderr: a bar on a terminal, plain lines otherwise.

    with Progress(9, "reproduce", quiet=args.quiet) as progress:
        for figure in figures:
            ...
            progress.advance(detail=f"Fig. {figure.number}")

On a terminal the bar is redrawn in place (at most ``redraw_seconds`` apart)
and ends with one summary line. In a log (stderr not a terminal: CI, a pipe)
it writes a plain line per step for short runs and one line per tenth of
the work for long ones, so a fine singularity map does not flood the log.
With ``quiet`` it writes nothing. Standard library only.
"""

from __future__ import annotations

import sys
import time

BAR_WIDTH = 24
PLAIN_LINES = 10  # at most about this many lines in a log, plus the last


class Progress:
    """A progress reporter for ``total`` steps of work.

    Args:
        total: number of steps (> 0).
        label: what is running, shown first on every line.
        quiet: write nothing.
        stream: where to write; default sys.stderr.
        redraw_seconds: least time between two redraws of the bar.
    """

    def __init__(
        self,
        total: int,
        label: str,
        *,
        quiet: bool = False,
        stream=None,
        redraw_seconds: float = 0.1,
    ):
        if int(total) != total or total <= 0:
            raise ValueError(f"progress needs a positive whole number of steps, got {total!r}")
        self.total = int(total)
        self.label = label
        self.done = 0
        self._stream = sys.stderr if stream is None else stream
        self._quiet = quiet
        self._redraw_seconds = redraw_seconds
        self._start = time.perf_counter()
        self._last_draw = -float("inf")
        self._last_plain = 0
        self._closed = False
        isatty = getattr(self._stream, "isatty", None)
        self._terminal = bool(isatty and isatty())

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(failed=exc_type is not None)

    @property
    def elapsed(self) -> float:
        """Seconds since the reporter was made."""
        return time.perf_counter() - self._start

    def advance(self, steps: int = 1, detail: str = "") -> None:
        """Records ``steps`` more steps done; ``detail`` names the last one."""
        self.done = min(self.total, self.done + steps)
        if self._quiet or self._closed:
            return
        if self._terminal:
            now = time.perf_counter()
            if self.done == self.total or now - self._last_draw >= self._redraw_seconds:
                self._last_draw = now
                self._write("\r" + self._bar(detail) + "\x1b[K")
        elif self._plain_line_due():
            self._last_plain = self.done
            self._write(self._plain(detail) + "\n")

    def close(self, failed: bool = False) -> None:
        """Ends the report with one summary line (the bar's line on a terminal)."""
        if self._closed:
            return
        self._closed = True
        if self._quiet:
            return
        state = "stopped" if failed else "done"
        summary = f"{self.label}: {state}, {self.done}/{self.total} in {self.elapsed:.1f} s"
        self._write(("\r" + summary + "\x1b[K" if self._terminal else summary) + "\n")

    def _plain_line_due(self) -> bool:
        if self.total <= 2 * PLAIN_LINES or self.done == self.total:
            return True
        step = self.total / PLAIN_LINES
        return int(self.done / step) > int(self._last_plain / step)

    def _fraction(self) -> str:
        return f"{self.done}/{self.total} {100 * self.done // self.total:3d}%"

    def _bar(self, detail: str) -> str:
        filled = BAR_WIDTH * self.done // self.total
        bar = "#" * filled + "." * (BAR_WIDTH - filled)
        line = f"{self.label} [{bar}] {self._fraction()} {self.elapsed:5.1f} s"
        return f"{line}  {detail}" if detail else line

    def _plain(self, detail: str) -> str:
        line = f"{self.label}: {self._fraction()}, {self.elapsed:.1f} s"
        return f"{line}, {detail}" if detail else line

    def _write(self, text: str) -> None:
        self._stream.write(text)
        self._stream.flush()
