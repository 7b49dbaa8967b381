"""Issue #13: runs on an existing Dask cluster of real processes (a scheduler and two workers on
localhost) equal, file by file, a single-process run, even when a worker is killed partway.
The tests that leave the workers alive share one cluster (starting one costs seconds of CPU in each
of its processes); the test that kills a worker has a cluster of its own."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pandas as pd
import pytest
from horizon_bench.core.journal import JOURNAL_NAME, read_journal
from horizon_bench.render.remote import CACHE_DIR

from tests.conftest import BLENDER_GENERATE

pytestmark = pytest.mark.slow  # a real scheduler and workers: every test here takes 6-45 s

ROOT = Path(__file__).resolve().parents[2]
DASK = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
WORKER = [sys.executable, "-m", "distributed.cli.dask_worker"]
HB = [sys.executable, "-m", "horizon_bench.benchmark.cli"]
# Four one-frame chunks: tasks for both workers, and no more render processes than that needs.
TINY = ["paper-plains", "--frames", "4", "--resolution", "64x48", "--renderer", "analytic", "--chunk-frames", "1"]


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "HORIZON_BENCH_SCHEDULER"}
    return {**env, "PYTHONPATH": str(ROOT), "COLUMNS": "200", **extra}


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _files(seq: Path) -> dict[str, str]:
    """SHA-256 of every image, mask and frame table of a sequence, by relative path."""
    out = {"frames.parquet": _sha(seq / "frames.parquet")}
    for sub in ("images", "masks"):
        out |= {p.relative_to(seq).as_posix(): _sha(p) for p in sorted((seq / sub).rglob("*.png"))}
    return out


class Cluster:
    """``dask scheduler`` and ``dask worker`` subprocesses on random free localhost ports."""

    def __init__(self, tmp: Path, workers: int = 2) -> None:
        self.tmp = tmp
        tmp.mkdir(exist_ok=True)
        self.procs: list[subprocess.Popen] = []
        self.workers: dict[str, subprocess.Popen] = {}
        info = tmp / "scheduler.json"
        log = open(tmp / "scheduler.log", "w")
        self.procs.append(subprocess.Popen([*DASK, "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                            "--scheduler-file", str(info)], stdout=log, stderr=log,
                                           start_new_session=True, env=_env()))  # fmt: skip
        deadline = time.monotonic() + 120
        while not info.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        self.address = json.loads(info.read_text())["address"]
        # Workers see only a temporary folder of their own: nothing is shared with the client's files.
        for i in range(workers):
            scratch = tmp / f"worker{i}"
            scratch.mkdir()
            wlog = open(tmp / f"worker{i}.log", "w")
            self.procs.append(subprocess.Popen([*WORKER, self.address, "--nthreads", "1", "--no-nanny",
                                                "--no-dashboard", "--name", f"w{i}", "--local-directory",
                                                str(scratch)], stdout=wlog, stderr=wlog, cwd=scratch,
                                               start_new_session=True, env=_env(TMPDIR=str(scratch))))  # fmt: skip
            self.workers[f"w{i}"] = self.procs[-1]
        self.wait_for_workers(workers)

    def client(self):
        from distributed import Client

        return Client(self.address, timeout="60s")

    def wait_for_workers(self, n: int) -> None:
        with self.client() as c:
            c.wait_for_workers(n, timeout=120)

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """One cluster for every test here that leaves its workers alive; each test keeps its data in
    its own ``tmp_path`` and asserts only on what its own runs left on the cluster."""
    c = Cluster(tmp_path_factory.mktemp("shared") / "cluster")
    try:
        yield c
    finally:
        c.close()


@pytest.fixture
def own_cluster(tmp_path):
    """A cluster of the test's own, for a test that kills one of its workers."""
    c = Cluster(tmp_path / "cluster")
    try:
        yield c
    finally:
        c.close()


def _run(*args, env=None, timeout=600) -> subprocess.CompletedProcess:
    return subprocess.run([*HB, *map(str, args)], capture_output=True, text=True, env=env or _env(), timeout=timeout)


def _first_dir(parent: Path, proc: subprocess.Popen) -> Path:
    while proc.poll() is None:
        found = sorted(parent.glob("*")) if parent.is_dir() else []
        if found:
            return found[0]
        time.sleep(0.05)
    raise AssertionError(f"the run ended before it made a sequence in {parent}")


def _kill_a_busy_worker(cluster: Cluster, seq: Path, proc: subprocess.Popen) -> tuple[str, int]:
    """Once the first item is recorded, SIGKILL (with its render process) a worker holding a task;
    its name and the number of items journalled by then (the journal is read after the kill)."""
    deadline = time.monotonic() + 300
    with cluster.client() as c:
        while time.monotonic() < deadline and proc.poll() is None:
            if len(read_journal(seq)) >= 1:
                processing = c.processing()
                busy = [w for w, keys in processing.items() if keys]
                if busy:
                    name = c.scheduler_info()["workers"][busy[0]]["name"]
                    os.killpg(cluster.workers[name].pid, signal.SIGKILL)
                    return name, len(read_journal(seq))
            time.sleep(0.05)
    raise AssertionError("the run finished before a worker could be killed")


def _tasks_done(cluster: Cluster) -> Counter[str]:
    """How many tasks of each kind (the function's name) the cluster's scheduler has seen finish
    since it started: a test subtracts the count from before its runs (the cluster is shared)."""

    def done(dask_scheduler) -> dict[str, int]:
        return {name: p.state_counts["memory"] for name, p in dask_scheduler.task_prefixes.items()}

    with cluster.client() as c:
        return Counter(c.run_on_scheduler(done))


def test_generate_on_a_cluster_named_by_the_environment_equals_one_process(cluster, tmp_path):
    one, many = tmp_path / "one", tmp_path / "many"
    assert _run("generate", *TINY, "--out", one).returncode == 0
    r = _run("generate", *TINY, "--out", many, env=_env(HORIZON_BENCH_SCHEDULER=cluster.address))
    assert r.returncode == 0, r.stderr
    assert _files(one) == _files(many)
    assert len(_files(many)) == 1 + 2 * 8  # the frame table; 4 frames x 2 cameras of images, of masks
    assert not (many / JOURNAL_NAME).exists()
    # The workers rendered in their own temporary folders and left nothing behind there.
    assert not list(cluster.tmp.glob("worker*/horizon-bench-chunk-*"))
    assert sorted(p.name for p in (many / "logs").iterdir()) == sorted(p.name for p in (one / "logs").iterdir())


def test_a_suite_on_a_cluster_survives_a_killed_worker_and_equals_one_process(own_cluster, tmp_path):
    cluster = own_cluster

    def suite(root: Path) -> Path:
        root.mkdir()
        p = root / "suite.toml"
        p.write_text(
            'name = "t"\n[[sequences]]\npreset = "paper-plains"\nframes = 12\nresolution = "64x48"\n'
            'renderer = "analytic"\nsamples = 1\nchunk_frames = 2\n'
            '[[detectors]]\ndetector = "gradient-sampling"\n[[detectors]]\ndetector = "ahrs-only"\n'
        )
        return p

    a, b = suite(tmp_path / "a"), suite(tmp_path / "b")
    assert _run("run", a, "--data", tmp_path / "a/data").returncode == 0
    proc = subprocess.Popen([*HB, "run", str(b), "--data", str(tmp_path / "b/data"), "--scheduler", cluster.address],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())  # fmt: skip
    seq_b = _first_dir(tmp_path / "b/data/sequences", proc)
    killed, journalled = _kill_a_busy_worker(cluster, seq_b, proc)
    # The kill landed mid-render: items were journalled, fewer than all (12 frames x 2 cameras).
    assert 1 <= journalled < 24, journalled
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    (seq_a,) = (tmp_path / "a/data/sequences").glob("*")
    assert seq_a.name == seq_b.name
    assert _files(seq_a) == _files(seq_b)
    with cluster.client() as c:  # the killed worker is gone; the other one finished its tasks
        names = [w["name"] for w in c.scheduler_info()["workers"].values()]
    assert killed not in names and len(names) == 1
    assert cluster.workers[killed].wait(timeout=60) == -signal.SIGKILL
    assert {"render_chunk_task", "detect_chunk_task", "score_task"} <= set(_tasks_done(cluster))
    for name in ("gradient-sampling", "ahrs-only"):
        assert _sha(seq_a / f"scores/{name}.parquet") == _sha(seq_b / f"scores/{name}.parquet")
        da, db = (pd.read_parquet(s / f"detections/{name}.parquet").drop(columns="runtime_s") for s in (seq_a, seq_b))
        pd.testing.assert_frame_equal(da, db)


def test_an_unreachable_scheduler_is_one_line(tmp_path):
    # Dask's connect timeout, which bounds the wait, shortened so the test does not wait its 30 s.
    env = _env(DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="3s")
    r = _run("generate", *TINY, "--out", tmp_path / "x", "--scheduler", "tcp://127.0.0.1:9", env=env, timeout=300)
    assert r.returncode == 2
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("error: --scheduler tcp://127.0.0.1:9: no Dask scheduler answers there")
    assert "Traceback" not in r.stderr


def test_a_sweep_on_a_cluster_equals_one_process(cluster, tmp_path):
    sweep = tmp_path / "s.toml"
    # Two chunks of two frames per sequence: tasks for both workers, half the render processes.
    sweep.write_text(
        'name = "s"\nahrs = ["paper-like", "typical"]\ndetector = "gradient-sampling"\n'
        '[sequence]\npreset = "paper-plains"\nframes = 4\nresolution = "64x48"\nrenderer = "analytic"\n'
        "samples = 1\nchunk_frames = 2\n[grid]\nsamples = [10, 20]\n"
    )
    for where, extra in (("one", []), ("many", ["--scheduler", cluster.address])):
        r = _run("sweep", sweep, "--data", tmp_path / where / "data", "--out", tmp_path / where / "out", *extra)
        assert r.returncode == 0, r.stderr
    a, b = (pd.read_csv(tmp_path / w / "out/s.csv") for w in ("one", "many"))
    # Timings (and the front drawn over them) differ between runs; the errors must not.
    cols = ["ahrs", "samples", "roll_mae_deg", "pitch_mae_deg", "mask_error_pct", "auc_hlw", "valid_frames"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    for seq in sorted((tmp_path / "one/data/sequences").iterdir()):
        assert _files(seq) == _files(tmp_path / "many/data/sequences" / seq.name)


def test_blender_on_a_cluster_equals_one_process(cluster, blender_whole, tmp_path):
    """bpy renders in the worker's private folder; the bytes that come back are a local run's
    (``blender_whole``: the same command in one process, made once for the test run and shared
    with tests/render/test_dataset.py, which saves a Blender generation of about 9 s of CPU)."""
    many = tmp_path / "many"
    r = _run(*BLENDER_GENERATE, "--out", many, "--scheduler", cluster.address)
    assert r.returncode == 0, r.stderr
    assert _files(blender_whole) == _files(many) and len(_files(many)) == 1 + 2 * 8


def test_a_fixed_point_sweep_on_a_cluster_equals_one_process(cluster, tmp_path):
    """Its designs run as tasks on the workers, which score from the masks' bytes they are sent."""
    from tests.benchmark.sweeps.test_fixed_point import sweep_text, wide_formats

    sweep = tmp_path / "f.toml"
    # Rendered (by the analytic renderer), so that the workers score against the masks' files.
    # A 2^14-step sine ROM: every process builds one per design, and equality needs no finer one.
    formats = wide_formats(tmp_path / "wide.toml", trig_addr=14)
    text = sweep_text(formats).replace('images = "analytic"', 'images = "rendered"')
    size = 'resolution = "160x120"'
    sweep.write_text(text.replace(size, f'{size}\nrenderer = "analytic"\nsamples = 1'))
    before = _tasks_done(cluster)
    for where, extra in (("one", []), ("many", ["--scheduler", cluster.address])):
        r = _run("sweep", sweep, "--data", tmp_path / where / "data", "--out", tmp_path / where / "out", *extra)
        assert r.returncode == 0, r.stderr
    a, b = (pd.read_csv(tmp_path / w / "out/tiny-fxp.csv") for w in ("one", "many"))
    # The base and three one-group designs, then the combined one unless it is one of them already.
    assert list(a.config[:4]) == ["base", "coordinates=20", "trig=16", "accumulator=12"] and len(a) in (4, 5)
    pd.testing.assert_frame_equal(a, b)
    assert "run_configuration" in _tasks_done(cluster) - before  # this test's run, not an earlier one's


def test_hardware_accuracy_on_a_cluster_equals_here(cluster, tmp_path):
    """The hardware sweep's detections run as tasks on the workers; synthesis stays with the client."""
    from horizon_bench.benchmark.scoring import detached
    from horizon_bench.benchmark.sweeps.fixed_point import frame_images
    from horizon_bench.benchmark.sweeps.hardware import accuracy, load_hardware_sweep
    from horizon_bench.core.tasks import map_tasks, open_client
    from horizon_bench.scenes.sequence import read_sequence

    seq_dir = tmp_path / "seq"
    assert _run("generate", "paper-plains", "--frames", "3", "--resolution", "160x120", "--renderer", "analytic",
                "--out", seq_dir).returncode == 0  # fmt: skip
    seq = read_sequence(seq_dir)
    sweep = load_hardware_sweep(ROOT / "results/sweeps/hardware.toml")
    configs = [(d, s) for d in sweep.designs for s in sweep.searches[:2]]
    images = frame_images(seq, analytic=False)
    here = map_tasks(None, accuracy, (seq, images, None, sweep), configs)
    portable, masks = detached(seq)
    assert masks and len(masks) == 6
    with open_client(scheduler=cluster.address) as client:
        there = map_tasks(client, accuracy, (portable, images, masks, sweep), configs)
    assert there == here
    assert {r["valid_frames"] for r in here} == {6}


def test_mitsuba_on_a_cluster_equals_one_process(cluster, tmp_path):
    """Mitsuba renders on the workers as Blender does; the bytes that come back are a local run's."""
    args = ["hills", "--frames", "1", "--resolution", "48x36", "--samples", "1", "--renderer", "mitsuba"]
    one, many = tmp_path / "one", tmp_path / "many"
    r = _run("generate", *args, "--out", many, "--scheduler", cluster.address)
    assert r.returncode == 0, r.stderr
    # The worker baked the sky once into its own cache; the local run reuses that bake, which is
    # keyed by what the sky depends on (and saves the test a second bake).
    (baked,) = cluster.tmp.glob(f"worker*/{CACHE_DIR}/sky-*.npz")
    (one / "cache").mkdir(parents=True)
    shutil.copy(baked, one / "cache" / baked.name)
    assert _run("generate", *args, "--out", one).returncode == 0
    assert _files(one) == _files(many) and len(_files(many)) == 1 + 2 * 2
    assert json.loads((many / "sequence.json").read_text())["renderer"]["name"] == "mitsuba"
