"""A stage's log file: what a stage and the libraries under it say while it works goes to
`<stage>/log.txt`, not the terminal, so a user sees one line per stage (and the progress
bars of long work, which `terminal()` keeps on the terminal).

Libraries in C++ (pycolmap's glog, open3d) write to file descriptor 2 directly, so the
descriptor itself is pointed at the log while the stage runs, not only Python's
sys.stderr; photoagent's own loggers write there from INFO up."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"
_terminal: TextIO | None = None  # the terminal's stderr while a stage log holds fd 2


def terminal() -> TextIO:
    """Where output meant for the user goes: the terminal's stderr, also while a stage's
    log holds file descriptor 2."""
    return _terminal or sys.stderr


class _Counter(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        self.count += 1


@contextlib.contextmanager
def stage_log(path: Path) -> Iterator[_Counter]:
    """Send file descriptor 2, sys.stderr and photoagent's loggers (INFO and up) to `path`
    (appended) while the block runs; yields a counter whose `count` is the warnings
    photoagent logged. Outside the main thread (fd 2 is the process's) only the loggers
    are redirected."""
    global _terminal
    logger = logging.getLogger("photoagent")
    counter = _Counter()
    with open(path, "a", buffering=1, encoding="utf-8") as log:
        handler = logging.StreamHandler(log)
        handler.setFormatter(logging.Formatter(_FORMAT, "%H:%M:%S"))
        old_level = logger.level
        logger.addHandler(handler)
        logger.addHandler(counter)
        logger.setLevel(min(logging.INFO, old_level or logging.INFO))
        redirect = threading.current_thread() is threading.main_thread()
        saved_fd, outer = None, _terminal
        if redirect:
            sys.stderr.flush()
            saved_fd = os.dup(2)
            if _terminal is None:  # the outermost stage log keeps the terminal
                _terminal = os.fdopen(os.dup(saved_fd), "w", buffering=1,
                                      encoding=getattr(sys.stderr, "encoding", None) or "utf-8")
            os.dup2(log.fileno(), 2)
        try:
            yield counter
        finally:
            logger.removeHandler(handler)
            logger.removeHandler(counter)
            logger.setLevel(old_level)
            if saved_fd is not None:
                sys.stderr.flush()
                os.dup2(saved_fd, 2)
                os.close(saved_fd)
                if outer is None and _terminal is not None:
                    _terminal.close()
                _terminal = outer


def warnings_logged(path: Path) -> int:
    """How many warnings photoagent wrote to the stage log `path` (0 without one)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as log:
            return sum(f" {logging.getLevelName(logging.WARNING)} " in line for line in log)
    except FileNotFoundError:
        return 0
