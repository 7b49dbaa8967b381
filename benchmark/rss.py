"""Peak memory of a command and of its worker processes, sampled over its whole run:

    python -m horizon_bench.benchmark.rss OUT.json -- horizon-bench generate ...

Every ``INTERVAL_S`` the resident set size (RSS) of the command's process and of each of its
descendants (the render workers, a Dask cluster's processes) is read with psutil. OUT.json gets
the command's peak, the largest peak of any descendant, how many descendants were seen, and the
command's own peak in each tenth of the run (flat memory shows as equal tenths). Sampling can
miss a spike shorter than the interval.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import psutil
from horizon_bench.core.jsontext import json_text

INTERVAL_S = 0.2
REPORT_S = 30.0
MIB = 1024 * 1024


def measure(cmd: list[str], report=None) -> dict:
    """Run ``cmd`` to its end and return its memory figures (MiB) and exit status; ``report`` gets
    the figures so far every ``REPORT_S`` (a long run shows how far it got)."""
    start = last = time.monotonic()
    proc = subprocess.Popen(cmd)
    root = psutil.Process(proc.pid)
    parent: list[tuple[float, float]] = []  # (seconds since start, RSS in MiB)
    workers: dict[int, float] = {}
    while proc.poll() is None:
        try:
            parent.append((time.monotonic() - start, root.memory_info().rss / MIB))
            for child in root.children(recursive=True):
                try:
                    workers[child.pid] = max(workers.get(child.pid, 0.0), child.memory_info().rss / MIB)
                except psutil.Error:  # the child ended between listing and reading
                    pass
        except psutil.Error:
            pass
        if report is not None and time.monotonic() - last > REPORT_S:
            last = time.monotonic()
            report(_figures(cmd, None, last - start, parent, workers))
        time.sleep(INTERVAL_S)
    return _figures(cmd, proc.returncode, time.monotonic() - start, parent, workers)


def _figures(cmd: list[str], returncode: int | None, total: float, parent: list, workers: dict) -> dict:
    tenths = [0.0] * 10
    for t, rss in parent:
        k = min(9, int(10 * t / max(total, 1e-9)))
        tenths[k] = max(tenths[k], rss)
    return {
        "command": cmd,
        "returncode": returncode,  # None: still running
        "seconds": round(total, 1),
        "parent_peak_mib": round(max((r for _, r in parent), default=0.0), 1),
        "parent_peak_by_tenth_mib": [round(v, 1) for v in tenths],
        "worker_peak_mib": round(max(workers.values(), default=0.0), 1),
        "worker_processes": len(workers),
        "worker_peaks_mib": [round(v, 1) for v in workers.values()],  # in the order they started
        "interval_s": INTERVAL_S,
    }


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[1] != "--":
        print("usage: python -m horizon_bench.benchmark.rss OUT.json -- COMMAND ...", file=sys.stderr)
        return 2
    out = Path(argv[0])

    def write(figures: dict) -> None:
        out.write_text(json_text(figures, indent=2) + "\n", encoding="utf-8")

    result = measure(argv[2:], write)
    write(result)
    print(json_text(result))
    return 0 if result["returncode"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
