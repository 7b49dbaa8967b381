"""``horizon-bench run``, ``sweep`` and ``leaderboard``."""

from __future__ import annotations

from pathlib import Path

import typer
from horizon_bench.benchmark.cli.generate import report_visibility
from horizon_bench.benchmark.cli.progress import progress_bar
from horizon_bench.benchmark.suite import DEFAULT_DATA, load_suite, run_suite, sequence_dir
from horizon_bench.core.tasks import SCHEDULER_ENV, scheduler_address
from rich.console import Console

DEFAULT_SUITE = Path("results/suites/demo.toml")
WORKERS = typer.Option(1, "--workers", min=1, max=64, help="Processes in parallel (a local Dask cluster).")
SCHEDULER = typer.Option(
    None, "--scheduler", envvar=SCHEDULER_ENV, help="Render, detect and score on the Dask cluster of this scheduler."
)


def _progress(bar):
    tasks: dict[str, int] = {}

    def update(label: str, done: int, total: int) -> None:
        if label not in tasks:
            tasks[label] = bar.add_task(label, total=total)
        bar.update(tasks[label], completed=done, total=total)

    return update


def run(
    suite: Path = typer.Argument(DEFAULT_SUITE, help="A suite TOML file (results/suites/)."),
    data: Path = typer.Option(DEFAULT_DATA, "--data", help="Where the suite's sequence directories live."),
    workers: int = WORKERS,
    scheduler: str | None = SCHEDULER,
    wait: bool = typer.Option(False, "--wait", help="Wait for other runs on a sequence instead of refusing."),
) -> None:
    """Render what is missing, detect and score: resumable, and nothing unchanged is recomputed."""
    s, _ = load_suite(suite)
    with progress_bar("items") as bar:
        results = run_suite(s, data, workers, _progress(bar), wait=wait, scheduler=scheduler_address(scheduler))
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
    data: Path = typer.Option(DEFAULT_DATA, "--data", help="Where the suite's sequence directories live."),
    out: Path = typer.Option(Path("results"), "--out", help="Folder for LEADERBOARD.md, leaderboard.csv and .html."),
) -> None:
    """Write results/LEADERBOARD.md, results/leaderboard.csv and a self-contained HTML report."""
    from horizon_bench.benchmark.leaderboard import write_leaderboard
    from horizon_bench.benchmark.machine import machine
    from horizon_bench.core.errors import HorizonBenchError

    s, sha = load_suite(suite)
    missing = [e.key for e in s.sequences if not (sequence_dir(data, e) / "scores").is_dir()]
    if missing:
        raise HorizonBenchError(f"no scores yet for {', '.join(missing)}; run  horizon-bench run {suite}  first")
    path = write_leaderboard(s, suite, sha, data, out, machine())
    Console().print(f"{path}, {out / 'leaderboard.csv'} and {out / 'leaderboard.html'} written")


def sweep(
    sweep_file: Path = typer.Argument(..., help="A sweep TOML file (results/sweeps/)."),
    data: Path = typer.Option(DEFAULT_DATA, "--data", help="Where the sweep's sequence directories live."),
    out: Path = typer.Option(Path("results/sweeps"), "--out", help="Folder for NAME.csv and NAME.png."),
    workers: int = WORKERS,
    scheduler: str | None = SCHEDULER,
    wait: bool = typer.Option(False, "--wait", help="Wait for other runs on a sequence instead of refusing."),
) -> None:
    """Run a parameter grid on one sequence per AHRS tier; table and error-time plot with the Pareto front.

    A fixed-point sweep (a file with a ``[words]`` table, like results/sweeps/fixed-point.toml) varies
    the word lengths of the fixed-point detector instead and plots error against total bits.
    """
    from horizon_bench.benchmark.fxp_sweep import is_fixed_point_sweep, run_fixed_point_sweep
    from horizon_bench.benchmark.sweep import load_sweep, run_sweep

    cluster = {"workers": workers, "scheduler": scheduler_address(scheduler), "wait": wait}
    if is_fixed_point_sweep(sweep_file):
        from horizon_bench.benchmark.fxp_sweep import load_fixed_point_sweep
        from horizon_bench.benchmark.hw_sweep import is_hardware_sweep, load_hardware_sweep

        # A bad file is its one error line, before a progress bar starts (and writes to stderr).
        (load_hardware_sweep if is_hardware_sweep(sweep_file) else load_fixed_point_sweep)(sweep_file)
        with progress_bar("runs") as bar:
            csv = run_fixed_point_sweep(sweep_file, _progress(bar), data, out, **cluster)
        Console().print(f"{csv} and {csv.with_suffix('.png')} written")
        return

    sw = load_sweep(sweep_file)
    with progress_bar("runs") as bar:
        table = run_sweep(sw, data, out, _progress(bar), **cluster)
    front = table[table.pareto].sort_values(["ahrs", "ms_per_frame"])
    Console().print(front.to_string(index=False))
    Console().print(f"{out / (sw.name + '.csv')} and {out / (sw.name + '.png')} written ({len(table)} runs)")
