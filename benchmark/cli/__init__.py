"""The ``horizon-bench`` command. Each command group lives in a module of its own."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator

import typer
from horizon_bench.benchmark.cli import (
    appearance,
    bench,
    calibrate,
    camera,
    check,
    detect,
    generate,
    horizon,
    import_,
    run,
    scene,
    score,
)
from horizon_bench.core.errors import HorizonBenchError

app = typer.Typer(
    name="horizon-bench",
    help="Synthetic benchmark and dataset generator for AHRS-aided horizon detection on distorted aerial images.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.add_typer(camera.app, name="camera")
app.command("horizon")(horizon.horizon)
app.command("generate")(generate.generate)
app.command("check")(check.check)
app.command("appearance")(appearance.appearance)
app.add_typer(scene.app, name="scene")
app.command("detect")(detect.detect)
app.command("show")(detect.show)
app.command("score")(score.score)
app.command("run")(run.run)
app.command("sweep")(run.sweep)
app.command("leaderboard")(run.leaderboard)
app.command("calibrate-confidence")(calibrate.calibrate_confidence)
app.add_typer(bench.app, name="bench")
app.add_typer(import_.app, name="import")


# Signals that stop a run as Ctrl-C does. SIGKILL cannot be caught: for it the render workers die
# with their parent (render.protocol) and the next run clears what was left (render.dataset).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Stopped(KeyboardInterrupt):
    """A stop signal, raised where Ctrl-C raises KeyboardInterrupt, so that every ``finally`` on
    the way out runs as for Ctrl-C: workers stopped, temporaries removed, the journal kept."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _raise_stopped(signum: int, _frame) -> None:
    raise Stopped(signum)


@contextlib.contextmanager
def _stop_signals_raise() -> Iterator[None]:
    """Turn :data:`STOP_SIGNALS` into :class:`Stopped` for the ``with`` body (the main thread
    only can set handlers; elsewhere, as in a test's thread, they stay as they are)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _raise_stopped) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def _stopped_by(exc: BaseException | None) -> Stopped | None:
    """The :class:`Stopped` that ``exc`` is, or was raised from (typer turns KeyboardInterrupt into
    ``Exit(130)``, then ``SystemExit``)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, Stopped):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def _stopped(stop: Stopped) -> int:
    """Say in one line that the run was stopped; the conventional status, 128 + the signal."""
    name = signal.Signals(stop.signum).name
    typer.echo(f"stopped by {name}: what was finished is kept; rerun the same command to resume", err=True)
    return 128 + stop.signum


def run_cli(argv: list[str] | None = None) -> int:
    """Run the command line in this process and return its exit status: user errors become one
    line on stderr and status 2, never a traceback. Ctrl-C, SIGTERM and SIGHUP stop the run
    cleanly (workers stopped, temporaries removed), say so in one line and return 128 + the signal
    (130, 143, 129)."""
    with _stop_signals_raise():
        try:
            app(args=argv, standalone_mode=True)
            return 0
        except Stopped as stop:
            return _stopped(stop)
        except HorizonBenchError as exc:
            stop = _stopped_by(exc)
            if stop is not None:  # an error met while stopping: the stop is the news
                return _stopped(stop)
            typer.echo(f"error: {exc}", err=True)
            return 2
        except SystemExit as exc:
            stop = _stopped_by(exc)
            if stop is not None:
                return _stopped(stop)
            if isinstance(exc.code, str):
                typer.echo(exc.code, err=True)
            return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)


def main() -> None:
    """The ``horizon-bench`` console script: :func:`run_cli`, then leave the process.

    The work is done and every file written. Leave without native destructors: pyarrow's (and
    OpenCV's) C++ thread pools torn down at exit while a worker thread lives make std::thread's
    destructor call std::terminate (exit 134, seen under load). atexit and buffers still run.
    """
    _leave(run_cli())


def _leave(code: int) -> None:
    import atexit
    import logging
    import os

    atexit._run_exitfuncs()
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
