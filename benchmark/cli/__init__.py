"""The ``horizon-bench`` command. Each command group lives in a module of its own."""

from __future__ import annotations

import sys

import typer
from horizon_bench.benchmark.cli import bench, camera, check, detect, generate, horizon, import_, run, scene, score
from horizon_bench.scenes.errors import HorizonBenchError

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
app.add_typer(scene.app, name="scene")
app.command("detect")(detect.detect)
app.command("show")(detect.show)
app.command("score")(score.score)
app.command("run")(run.run)
app.command("sweep")(run.sweep)
app.command("leaderboard")(run.leaderboard)
app.add_typer(bench.app, name="bench")
app.add_typer(import_.app, name="import")


def run_cli(argv: list[str] | None = None) -> int:
    """Run the command line in this process and return its exit status: user errors become one
    line on stderr and status 2, never a traceback."""
    try:
        app(args=argv, standalone_mode=True)
        return 0
    except HorizonBenchError as exc:
        typer.echo(f"error: {exc}", err=True)
        return 2
    except SystemExit as exc:
        if isinstance(exc.code, str):
            typer.echo(exc.code, err=True)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)


def main() -> None:
    """The ``horizon-bench`` console script: :func:`run_cli`, then leave the process.

    The work is done and every file is written and renamed. Leave without running native
    destructors: pyarrow's C++ thread pools (and OpenCV's) are torn down at interpreter exit while a
    worker thread may still be alive, and std::thread's destructor then calls std::terminate
    ("terminate called without an active exception", exit 134), seen under load with two
    concurrent runs. Python-level cleanup (atexit, buffers) still runs first.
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
