"""``horizon-bench run``, ``sweep`` and ``leaderboard``."""

from __future__ import annotations

from pathlib import Path

import typer
from horizon_bench.benchmark.cli.options import (
    WAIT,
    WAIT_TIMEOUT,
    data_option,
    lock_wait,
    out_folder_option,
    scheduler_option,
    workers_option,
)
from horizon_bench.benchmark.cli.progress import progress_updates
from horizon_bench.benchmark.cli.reports import report_visibility
from horizon_bench.core.tasks import scheduler_address
from rich.console import Console

DEFAULT_SUITE = Path("results/suites/demo.toml")


def run(
    suite: Path = typer.Argument(DEFAULT_SUITE, help="A suite TOML file (results/suites/)."),
    data: Path = data_option("the suite's"),
    workers: int = workers_option(),
    scheduler: str | None = scheduler_option("Render, detect and score"),
    wait: bool = WAIT,
    wait_timeout: float | None = WAIT_TIMEOUT,
) -> None:
    """Render what is missing, detect and score: resumable, and nothing unchanged is recomputed."""
    from horizon_bench.benchmark.suite import load_suite, run_suite, sequence_dir

    s, _ = load_suite(suite)
    with progress_updates("items") as progress:
        results = run_suite(s, data, workers, progress, lock_wait(wait, wait_timeout), scheduler_address(scheduler))
    con = Console()
    for entry in s.sequences:
        if not entry.imported:
            report_visibility(sequence_dir(data, entry), con)
    for seq, dets in results.items():
        con.print(f"[bold]{seq}[/bold]")
        for name, r in dets.items():
            con.print(
                f"  {name:28s} roll {r['roll_mae_deg']:6.2f}  pitch {r['pitch_mae_deg']:6.2f} deg"
                f"  mask {r['mask_error_pct']:6.2f} %  AUC {r['auc_hlw']:.3f}  valid {r['valid_frames']}/{r['frames']}"
            )


def leaderboard(
    suite: Path = typer.Argument(DEFAULT_SUITE, help="The suite whose results to publish."),
    data: Path = data_option("the suite's"),
    out: Path = out_folder_option(Path("results"), "Folder for LEADERBOARD.md, leaderboard.csv and .html."),
) -> None:
    """Write results/LEADERBOARD.md, results/leaderboard.csv and a self-contained HTML report."""
    from horizon_bench.benchmark.leaderboard import publish_leaderboard

    path = publish_leaderboard(suite, data, out)
    Console().print(f"{path}, {out / 'leaderboard.csv'} and {out / 'leaderboard.html'} written")


def sweep(
    sweep_file: Path = typer.Argument(..., help="A sweep TOML file (results/sweeps/)."),
    data: Path = data_option("the sweep's"),
    out: Path = out_folder_option(Path("results/sweeps"), "Folder for NAME.csv and NAME.png."),
    workers: int = workers_option(),
    scheduler: str | None = scheduler_option("Render, detect and score"),
    wait: bool = WAIT,
    wait_timeout: float | None = WAIT_TIMEOUT,
) -> None:
    """Run a parameter grid on one sequence per AHRS tier; table and error-time plot with the Pareto front.

    A fixed-point sweep (a file with a ``[words]`` table, like results/sweeps/fixed-point.toml) varies
    the word lengths of the fixed-point detector instead and plots error against total bits.
    """
    from horizon_bench.benchmark.sweeps.files import load_sweep, run_sweep_file

    load_sweep(sweep_file)  # a bad file is its one error line, before a progress bar starts
    cluster = {"workers": workers, "scheduler": scheduler_address(scheduler), "wait": lock_wait(wait, wait_timeout)}
    with progress_updates("runs") as progress:
        res = run_sweep_file(sweep_file, progress, data, out, **cluster)
    if res.front is not None:
        Console().print(res.front.to_string(index=False))
    Console().print(f"{res.csv} and {res.csv.with_suffix('.png')} written ({res.runs} runs)")
