"""The options several commands share, defined once, with their choices from the registries
(renderers: ``render.base.REGISTRY``; detectors: ``detector.base.available``; AHRS tiers:
``scenes.spec.AHRS_TIERS``), and the checks of an option's value made before any work.

The command modules import the library function they call inside the command: the libraries
load pandas, pyarrow and numba at import time, which ``horizon-bench --help`` must not wait for.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Any

import typer
from horizon_bench.core.errors import HorizonBenchError, InvalidParameterError
from horizon_bench.core.files import FileWriteError, require_folder_of, require_output_folder
from horizon_bench.core.locking import Wait, check_wait
from horizon_bench.core.tasks import SCHEDULER_ENV
from horizon_bench.detector.base import available
from horizon_bench.render.base import REGISTRY, renderer_class
from horizon_bench.scenes.spec import AHRS_TIERS, LOOKS

# The choices of --renderer and --ahrs, from where each is defined.
Renderer = StrEnum("Renderer", [(name, name) for name in REGISTRY])
Tier = StrEnum("Tier", [(t.replace("-", "_"), t) for t in AHRS_TIERS])
Look = StrEnum("Look", [(name, name) for name in LOOKS])
DETECTORS_HELP = f"One of: {', '.join(available())}."


def workers_option(what: str = "Processes") -> Any:
    """``--workers N``: ``what`` run in parallel on a local Dask cluster (1: in this process)."""
    return typer.Option(1, "--workers", min=1, max=64, help=f"{what} in parallel (a local Dask cluster).")


def scheduler_option(what: str) -> Any:
    """``--scheduler ADDRESS`` (or the environment variable): do ``what`` on that Dask cluster."""
    return typer.Option(
        None,
        "--scheduler",
        envvar=SCHEDULER_ENV,
        help=f"{what} on the Dask cluster of this scheduler (tcp://HOST:PORT).",
    )


def _default_data() -> Path:
    from horizon_bench.benchmark.suite import DEFAULT_DATA  # the library's default, read when the command runs

    return DEFAULT_DATA


def data_option(what: str) -> Any:
    """``--data``: where ``what``'s sequence directories live (default: the library's, ``data``)."""
    return typer.Option(
        default_factory=_default_data, show_default="data", help=f"Where {what} sequence directories live."
    )


def json_option(what: str = "") -> Any:
    """``--json``: print one JSON object (``what``: which, after a colon) instead of a table."""
    return typer.Option(False, "--json", help=f"Print one JSON object{what}.")


WAIT = typer.Option(
    False, "--wait", help="Wait for another run on the sequence to finish instead of refusing (no time limit)."
)
# Typer has no option whose value may be left out (``--wait [SECONDS]``): a bounded wait is an option of its own.


def _seconds(timeout: float | None) -> float | None:
    """``--wait-timeout``, refused before any work unless a finite number of seconds >= 0."""
    try:
        return None if timeout is None else check_wait(timeout)
    except HorizonBenchError:
        raise InvalidParameterError("--wait-timeout", timeout, "a finite number of seconds >= 0") from None


WAIT_TIMEOUT = typer.Option(
    None,
    "--wait-timeout",
    metavar="SECONDS",
    callback=_seconds,
    help="Wait at most SECONDS for another run, then refuse (implies --wait).",
)


def lock_wait(wait: bool, timeout: float | None) -> Wait:
    """The library's ``wait`` from ``--wait`` and ``--wait-timeout``: the seconds when a timeout
    is given, else whether to wait without limit."""
    return wait if timeout is None else timeout


def _out_folder(path: Path | None) -> Path | None:
    """``--out`` that must be a folder (made if missing): a plain file is refused now, before the work."""
    return None if path is None else require_output_folder(path, "--out")


def _out_file(path: Any) -> Any:
    """``--out`` that names a file to write: its folder must exist and it must not be a folder, checked now."""
    if path is not None:
        if Path(path).is_dir():
            raise FileWriteError(f"--out {path}: is a folder; name the file to write")
        require_folder_of(path, "--out")
    return path


def out_folder_option(default: Path | None, help: str) -> Any:
    """``--out FOLDER``, refused before any work when it is a plain file."""
    return typer.Option(default, "--out", help=help, callback=_out_folder)


def out_file_option(default: Any, help: str) -> Any:
    """``--out FILE``, refused before any work when it is a folder or its folder does not exist."""
    return typer.Option(default, "--out", help=help, callback=_out_file)


def renderer_names(text: str) -> list[str]:
    """``--renderer``'s comma-separated names, each registered and named once."""
    names = [r.strip() for r in text.split(",") if r.strip()]
    if not names or len(set(names)) != len(names):
        allowed = f"comma-separated renderer names, each once: {','.join(REGISTRY)}"
        raise InvalidParameterError("--renderer", text, allowed)
    for r in names:
        renderer_class(r)  # an unknown name is refused naming the registered ones
    return names


def look_list(text: str) -> list[str]:
    """``--look``'s comma-separated look names (``scenes.spec.LOOKS``), each once; ``""``: none."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if len(set(names)) != len(names) or any(n not in LOOKS for n in names):
        raise InvalidParameterError("--look", text, f"comma-separated look names, each once: {','.join(LOOKS)}")
    return names
