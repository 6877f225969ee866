"""One rich progress bar style for long work (captures, training, reflection)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from photoagent.stagelog import terminal


@contextlib.contextmanager
def progress_bar(description: str, total: int) -> Iterator[Callable[[], None]]:
    """Show a bar on the terminal's stderr (also inside a stage's log: stagelog.py) while
    the work lasts; yields `advance()`. Quiet when stderr is not a terminal. Writes to
    sys.stderr meanwhile are left alone: in a stage they belong in its log."""
    console = Console(file=terminal())
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console, transient=True,
                  redirect_stdout=False, redirect_stderr=False,
                  disable=not console.is_terminal) as progress:
        task = progress.add_task(description, total=total)
        yield lambda: progress.advance(task)
