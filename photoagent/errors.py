"""Errors a user can act on. The CLI prints each as one line (the traceback only with
--debug) and exits with the error's code."""

from __future__ import annotations

import errno
from typing import Any


class PhotoAgentError(Exception):
    """Base class; `exit_code` is what the CLI exits with."""

    exit_code = 1


class InputError(PhotoAgentError):
    """A file, field or option is missing, corrupt, foreign or stale."""

    exit_code = 2


class StaleArtifact(InputError):
    """An artifact whose recorded input no longer matches the file on disk."""


class CorruptOutput(InputError):
    """A file a stage wrote no longer has the sha256 its artifact recorded."""


class NothingDetected(InputError):
    """Detect found no object in the captured views."""


class NotImplementedStage(PhotoAgentError):
    """The stage is part of the pipeline but its module is not built yet."""

    exit_code = 3


class StageBusy(PhotoAgentError):
    """Another process holds the lock of this stage in this run directory."""

    exit_code = 4


class Unreachable(PhotoAgentError):
    """No reachable, collision-free pose for the configured arm near the one asked for."""

    exit_code = 6


class LMMError(PhotoAgentError):
    """The model refused, or gave no valid answer within the allowed attempts."""

    exit_code = 5


def validation_message(err: dict[str, Any], what: str) -> str:
    """One pydantic error as "<what> is <value>: expected <...>", where `what` names the
    field or config key; the value is left out for a mapping (the error is about it whole).
    """
    message = str(err["msg"]).removeprefix("Value error, ")
    if message.startswith("Input should be "):
        wanted = message.removeprefix("Input should be ")
        message = "expected " + ("a value " if wanted.startswith(("greater", "less")) else ""
                                 ) + wanted
    if err.get("type") in ("too_short", "too_long"):  # "List should have at least 3 items..."
        bound = "at least" if err["type"] == "too_short" else "at most"
        limit = (err.get("ctx") or {}).get("min_length" if bound == "at least" else "max_length")
        message = f"expected {bound} {limit} items"
    value = err.get("input")
    shown = ":" if isinstance(value, dict) else f" is {shorten(repr(value))}:"
    return f"{what}{shown} {message}"


SHOWN = 200  # characters of a value an error message shows


def shorten(text: str) -> str:
    """`text` cut to SHOWN characters, saying how much was left out."""
    if len(text) <= SHOWN:
        return text
    return f"{text[:SHOWN]}... ({len(text) - SHOWN} more characters)"


_OS_CAUSES = {errno.ENOSPC: "no space left on the device", errno.EROFS: "read-only file system",
              errno.EACCES: "permission denied", errno.EPERM: "permission denied",
              errno.EISDIR: "is a directory, expected a file",
              errno.ENOTDIR: "a part of the path is not a directory",
              errno.EEXIST: "exists already", errno.ENOENT: "no such file or directory",
              errno.EDQUOT: "disk quota exceeded"}


def os_error_message(e: OSError) -> str | None:
    """A file system's OSError as "<path>: <plain cause>" (the error's own words where it
    has no plain one here); None for another kind (a refused connection, a timeout), which
    is no fault of a file the user can mend."""
    if e.filename is None and e.errno not in _OS_CAUSES:
        return None
    cause = _OS_CAUSES.get(e.errno or 0, e.strerror or str(e))
    where = e.filename if e.filename is not None else "a file"
    also = f" (and {e.filename2})" if e.filename2 is not None else ""
    notes = "".join(f"; {note}" for note in getattr(e, "__notes__", []))
    return f"{where}{also}: {cause}{notes}"
