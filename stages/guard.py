"""How every command is called and reports: the options they share, the consoles, and
`guarded`, which turns an error into one line on stderr and an exit code. Shared by
stages/cli.py, the run.yaml commands (stages/run_spec.py) and the tools (stages/tools.py)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from photoagent.errors import InputError, PhotoAgentError, os_error_message

console = Console()
err_console = Console(stderr=True, soft_wrap=True)
options = {"debug": False}  # `photoagent --debug`: errors show their traceback

RunArg = Annotated[Path, typer.Argument(help="The run directory, e.g. runs/run01.")]
ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="A YAML config overlay.", exists=True)
]
OverrideOpt = Annotated[
    list[str] | None,
    typer.Option("--override", "-o", help="Set a config key: -o section.key=value (repeatable)."),
]
ForceOpt = Annotated[bool, typer.Option("--force", help="Rerun even when up to date.")]
SceneOpt = Annotated[str | None, typer.Option(help="Simulated scene name or YAML path.")]
SourceOpt = Annotated[
    str | None, typer.Option(help="Capture source: sim, folder:DIR, realsense, opencv:N.")
]
InstructionOpt = Annotated[str | None, typer.Option(help="What photo you want, in words.")]
SeedOpt = Annotated[int | None, typer.Option(help="Scene variant seed.")]


def guarded(fn: Callable[[], None]) -> None:
    """Run a command body; errors become one line on stderr and an exit code: a
    PhotoAgentError's own, 2 for a file system's error (the path and the plain cause:
    errors.os_error_message), 1 for anything else (a bug, a network fault)."""
    try:
        fn()
    except PhotoAgentError as e:
        _report(str(e), e.exit_code)
    except KeyboardInterrupt:
        err_console.print("[bold red]interrupted[/]: earlier artifacts are left as they were")
        raise typer.Exit(130) from None
    except Exception as e:
        message = os_error_message(e) if isinstance(e, OSError) else None
        if message is not None:  # a directory for a file, a full disk, a read-only run
            _report(message, InputError.exit_code)
        if options["debug"]:
            err_console.print_exception()
            raise typer.Exit(1) from None
        err_console.print(
            f"[bold red]error:[/] {type(e).__name__}: {e} (rerun with --debug for the traceback)",
            highlight=False,
        )
        raise typer.Exit(1) from None


def _report(message: str, code: int) -> None:
    """One line on stderr (after the traceback with --debug), then exit with `code`."""
    if options["debug"]:
        err_console.print_exception()
    err_console.print(f"[bold red]error:[/] {message}", highlight=False)
    raise typer.Exit(code) from None
