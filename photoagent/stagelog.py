"""A stage's log file: what a stage and the libraries under it say while it works goes to
`<stage>/log.txt`, not the terminal, so a user sees one line per stage (and the progress
bars of long work, which photoagent/progress.py keeps on the terminal).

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

from photoagent import progress

_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


@contextlib.contextmanager
def stage_log(path: Path) -> Iterator[None]:
    """Send file descriptor 2, sys.stderr and photoagent's loggers (INFO and up) to `path`
    (appended) while the block runs (`warnings_logged` counts what it holds). Outside the
    main thread (fd 2 is the process's) only the loggers are redirected."""
    logger = logging.getLogger("photoagent")
    with open(path, "a", buffering=1, encoding="utf-8") as log:
        handler = logging.StreamHandler(log)
        handler.setFormatter(logging.Formatter(_FORMAT, "%H:%M:%S"))
        old_level = logger.level
        logger.addHandler(handler)
        logger.setLevel(min(logging.INFO, old_level or logging.INFO))
        redirect = threading.current_thread() is threading.main_thread()
        saved_fd, outer = None, progress.kept_terminal()
        if redirect:
            sys.stderr.flush()
            saved_fd = os.dup(2)
            if outer is None:  # the outermost stage log keeps the terminal
                progress.keep_terminal(os.fdopen(
                    os.dup(saved_fd), "w", buffering=1,
                    encoding=getattr(sys.stderr, "encoding", None) or "utf-8"))
            os.dup2(log.fileno(), 2)
        try:
            yield
        finally:
            logger.removeHandler(handler)
            logger.setLevel(old_level)
            if saved_fd is not None:
                sys.stderr.flush()
                os.dup2(saved_fd, 2)
                os.close(saved_fd)
                if outer is None:
                    kept = progress.kept_terminal()
                    progress.keep_terminal(None)
                    if kept is not None:
                        kept.close()


def warnings_logged(path: Path) -> int:
    """How many warnings photoagent wrote to the stage log `path` (0 without one)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as log:
            return sum(f" {logging.getLevelName(logging.WARNING)} " in line for line in log)
    except FileNotFoundError:
        return 0
