"""One rich progress bar style for long work (captures, training, reflection)."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from typing import TextIO

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

# The terminal's stderr while a stage's log holds file descriptor 2 (stagelog.py).
_kept: TextIO | None = None


def terminal() -> TextIO:
    """Where output meant for the user goes: the terminal's stderr, also while a stage's
    log holds file descriptor 2."""
    return _kept or sys.stderr


def kept_terminal() -> TextIO | None:
    """The terminal stream a stage log keeps (None: fd 2 is the terminal's own)."""
    return _kept


def keep_terminal(stream: TextIO | None) -> None:
    """Send the bars to `stream` (a copy of the terminal's stderr) while fd 2 points
    elsewhere; None: back to sys.stderr."""
    global _kept
    _kept = stream


@contextlib.contextmanager
def progress_bar(description: str, total: int) -> Iterator[Callable[[], None]]:
    """Show a bar on the terminal's stderr (also inside a stage's log: stagelog.py) while
    the work lasts, with the time spent and an estimate of the time left; yields
    `advance()`. Quiet when stderr is not a terminal. Writes to
    sys.stderr meanwhile are left alone: in a stage they belong in its log."""
    console = Console(file=terminal())
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console, transient=True,
                  redirect_stdout=False, redirect_stderr=False,
                  disable=not console.is_terminal) as progress:
        task = progress.add_task(description, total=total)
        yield lambda: progress.advance(task)
