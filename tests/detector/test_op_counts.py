"""The datapath operation counts against the code: the detectors run on a tiny camera with their
compiled kernels replaced by the kernels' own Python source under a line tracer, so each loop's
trips are counted as they happen; and the per-iteration arithmetic of the region solve, the cell
sums and the distortion against an operator count of their source."""

import ast
import inspect
import math
import sys
from collections import Counter

import numpy as np
import pytest
from horizon_bench.detector import gradient_sampling, kernels, op_counts, region_kernels, robust
from horizon_bench.detector.base import FrameInput, make_detector
from horizon_bench.scenes.attitude import Attitude
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.lines import wrap_deg
from horizon_bench.scenes.synthetic import horizon_image

CAMERA = Camera.from_fov(96, 64, 60.0, -0.05, 0.01)
ATTITUDE = Attitude(0.0, 1.0, 4.0)


class Traced:
    """A kernel's Python source run under a line tracer: per stripped source line, its executions."""

    def __init__(self, kernel):
        self.fn = kernel.py_func
        lines, start = inspect.getsourcelines(self.fn)
        self.text = {start + i: line.strip() for i, line in enumerate(lines)}
        self.hits: Counter = Counter()
        self.calls: list[tuple] = []

    def __call__(self, *args):
        code = self.fn.__code__

        def local(frame, event, arg):
            if event == "line":
                self.hits[frame.f_lineno] += 1
            return local

        def tracer(frame, event, arg):
            return local if frame.f_code is code else None

        self.calls.append(args)
        old = sys.gettrace()
        sys.settrace(tracer)
        try:
            return self.fn(*args)
        finally:
            sys.settrace(old)

    def count(self, prefix: str, lines: int = 1) -> int:
        """Executions of the ``lines`` source lines that start with ``prefix``, together."""
        found = [n for n, t in self.text.items() if t.startswith(prefix)]
        assert len(found) == lines, f"{prefix!r} matches {len(found)} lines of {self.fn.__name__}"
        return sum(self.hits[n] for n in found)


def _frame():
    img = horizon_image(CAMERA, ATTITUDE, seed=5)
    return img, FrameInput(Calibration(CAMERA), ATTITUDE.yaw_deg, ATTITUDE.pitch_deg + 2.0, ATTITUDE.roll_deg - 2.0)


def test_robust_trips_are_the_kernels_loop_executions(monkeypatch):
    params = {"cells": 16, "edges": 12, "window": 1.5}
    traced = {name: Traced(getattr(region_kernels, name)) for name in ("cell_features", "split_scores",
                                                                        "edge_profiles", "fit_line_tukey")}  # fmt: skip
    for name, t in traced.items():
        monkeypatch.setattr(robust, name, t)
    img, frame = _frame()
    det = make_detector("robust", params)
    assert det.detect(img, frame).valid  # the refinement ran
    count = op_counts.robust_ops(det.params, CAMERA)
    trips, z = count.trips, op_counts.robust_sizes(det.params, CAMERA)
    cf, ss, ep, tk = (traced[n] for n in ("cell_features", "split_scores", "edge_profiles", "fit_line_tukey"))
    assert cf.count("buf[n] = img[v, u]") == trips["cell_reads"] == count.stages["cells"].reads
    assert len(ss.calls[0][3]) == trips["angles"]  # the thetas Robust.detect searched
    assert ss.count("_cell_sums(xs[c]", lines=1) == trips["cell_sums"]  # the whole grid once
    assert ss.count("b = math.floor(") == trips["binned"]
    assert ss.count("ns = sky[0]") == trips["splits"]
    # One-region splits skip their solves on the CPU; the fixed schedule solves every split.
    solved = ss.count("lv_s = _region_log_var(")
    assert 0 < solved <= trips["splits"] and ss.count("lv_g = _region_log_var(") == solved
    assert ep.count("a = pu - u0") == trips["profile_samples"] == z["edges"] * z["profile"]
    assert 4 * trips["profile_samples"] == count.stages["edges"].reads
    assert ep.count("s = sign * (before - after) / side_px") == trips["steps"]
    assert tk.count("res[i] = abs(") == trips["tukey_points"]
    assert count.total.reads == cf.count("buf[n] = img[v, u]") + 4 * ep.count("a = pu - u0")
    assert count.total.logs == 2 * trips["region_solves"]


def test_gradient_sampling_trips_are_the_kernels_loop_executions(monkeypatch):
    params = {"samples": 6, "deg_range": 3.0, "deg_step": 1.0, "shift_range_px": 10.0, "shift_step_px": 2.0,
              "length_factor": 0.8, "min_pairs": 1}  # fmt: skip
    t = Traced(kernels.search_kernel)
    monkeypatch.setattr(gradient_sampling, "search_kernel", t)
    img, frame = _frame()
    det = make_detector("gradient-sampling", params)
    assert det.detect(img, frame).valid
    count = op_counts.gradient_sampling_ops(det.params, CAMERA)
    trips = count.trips
    assert t.count("c = math.cos(angles[r])") == trips["rotations"] == 7
    assert t.count("bu = center_u + offsets[i] * dr_u") == trips["base_points"] == 7 * 6
    # Every base point's grid meets the image here, so none is skipped: each grid point is read once.
    assert t.count("vals[j] = img[int(iv), int(iu)]") == trips["grid_points"] == count.total.reads
    assert t.count("x = (pu[j] - cx) * ifx") == trips["grid_points"]  # distorted (the camera has k1, k2)
    assert t.count("if ok[a] and ok[b]:") == trips["pairs"]
    assert t.count("if counts[q] >= min_pairs:") == trips["candidates"] == 7 * 11
    assert count.total.divs == trips["candidates"]


def _arith(node: ast.AST) -> op_counts.Ops:
    """The arithmetic an expression or statement writes, by the module's categories."""
    c = Counter()
    for n in ast.walk(node):
        if isinstance(n, ast.BinOp):
            kind = {ast.Mult: "mults", ast.Pow: "mults", ast.Add: "adds", ast.Sub: "adds", ast.Div: "divs"}
            c[kind[type(n.op)]] += 1
        elif isinstance(n, ast.Compare):
            c["comps"] += len(n.ops)
        elif isinstance(n, ast.Call):
            name = ast.unparse(n.func)
            if name in ("min", "max", "abs"):
                c["comps"] += 1
            elif name == "math.log":
                c["logs"] += 1
            elif name in ("math.sin", "math.cos", "math.atan2"):
                c["trig"] += 1
    return op_counts.Ops(**c)


def _body(module, name: str) -> ast.FunctionDef:
    """The function ``name`` of ``module``'s source (its private helpers too, read, not imported)."""
    tree = ast.parse(inspect.getsource(module))
    return next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == name)


def test_the_region_solve_and_the_cell_sums_cost_what_their_source_writes():
    # Every statement of _region_log_var is float arithmetic on the sums (no index arithmetic).
    solve = _body(region_kernels, "_region_log_var")
    assert sum((_arith(s) for s in solve.body), op_counts.Ops()) == op_counts.region_log_var_ops(plane=True)
    plane = next(s for s in solve.body if isinstance(s, ast.If))
    without = sum((_arith(s) for s in solve.body if s is not plane), op_counts.Ops())
    assert without == op_counts.region_log_var_ops(plane=False)
    assert sum((_arith(s) for s in _body(region_kernels, "_cell_sums").body), op_counts.Ops()) == op_counts.CELL_SUMS


@pytest.mark.parametrize(("module", "kernel"), [(kernels, "search_kernel"), (region_kernels, "edge_profiles")])
def test_the_distortion_costs_what_both_kernels_write(module, kernel):
    blocks = [n for n in ast.walk(_body(module, kernel)) if isinstance(n, ast.If) and ast.unparse(n.test) == "distort"]
    assert len(blocks) == 1
    stmts = blocks[0].body
    if isinstance(stmts[0], ast.For):  # search_kernel: a loop over the grid
        stmts = stmts[0].body
    assert sum((_arith(s) for s in stmts), op_counts.Ops()) == op_counts.DISTORT


def test_paper_camera_counts_and_ratio():
    cam = Camera.from_fov(1928, 1208, 60.0, -0.08, 0.02)
    paper = op_counts.gradient_sampling_ops(gradient_sampling.GradientSamplingParams(), cam)
    # The paper's search: 31 rotations x 20 base points x (49 shifts + 2 gap) grid points, each read once.
    assert paper.total.reads == 31 * 20 * 51
    assert paper.trips["candidates"] == 31 * 49
    r = op_counts.robust_ops(robust.RobustParams(), cam)
    assert r.trips["cells"] == 64 * 40 and r.trips["angles"] == 15
    assert r.stages["cells"].reads == 64 * 40 * 9
    ratio = op_counts.compare_ops(r, paper)
    assert ratio["reads"] == pytest.approx(r.total.reads / paper.total.reads)
    assert math.isnan(ratio["logs"])  # the paper's search takes no logarithm
    assert np.isfinite(ratio["arithmetic"]) and ratio["arithmetic"] > 1.0


def test_the_weight_cap_keeps_a_clear_horizon_and_counts_its_median():
    img, frame = _frame()
    plain, capped = make_detector("robust", {"edges": 12}), make_detector("robust", {"edges": 12, "weight_cap": 1.0})
    a, b = plain.detect(img, frame), capped.detect(img, frame)
    assert a.valid and b.valid
    assert abs(wrap_deg(a.roll_deg - b.roll_deg)) < 0.1 and abs(a.pitch_deg - b.pitch_deg) < 0.1
    # The cap adds, per edge point, the median's log2(m) comparisons, a product and a minimum.
    with_cap = op_counts.robust_ops(capped.params, CAMERA).stages["tukey"]
    without = op_counts.robust_ops(plain.params, CAMERA).stages["tukey"]
    extra = {k: getattr(with_cap, k) - getattr(without, k) for k in ("comps", "mults", "adds")}
    assert extra == {"comps": 12 * (math.ceil(math.log2(12)) + 1), "mults": 12, "adds": 0}
