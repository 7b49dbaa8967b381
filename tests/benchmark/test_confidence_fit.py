"""The confidence refit: the coefficients of a known logistic model recovered from detections
drawn from it, and the fit read from a suite's sequence through the real scorer."""

import json

import numpy as np
import pandas as pd
import pytest
import typer
from horizon_bench.benchmark import confidence_fit
from horizon_bench.benchmark.cli.calibrate import calibrate_confidence
from horizon_bench.benchmark.metrics import score_detections
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.seeding import rng
from horizon_bench.core.tables import detections_path, scores_path, write_detections, write_scores
from horizon_bench.detector.robust import RobustParams
from horizon_bench.render.create import create_or_open
from horizon_bench.scenes.lines import HorizonLine
from horizon_bench.scenes.spec import load_spec, with_overrides
from scipy.special import expit
from typer.testing import CliRunner

TRUTH = np.array([-3.8, 0.25, 4.0, 1.7])  # RobustParams' defaults: bias, mass, agree, gain


def _features(gen: np.random.Generator, n: int) -> np.ndarray:
    return np.column_stack([gen.uniform(0, 1, n), gen.uniform(0, 1, n), gen.uniform(0, 2.5, n)])


def test_the_fit_recovers_a_known_logistic_model():
    gen = rng(23, "confidence-fit-test")
    x = _features(gen, 40_000)
    right = gen.random(len(x)) < expit(TRUTH[0] + x @ TRUTH[1:])
    coef = confidence_fit.fit_logistic(x, right)
    # Standard errors at this size are 0.02 to 0.05 (from the Fisher information): 0.2 is four of
    # them; the L2 of 1e-3 on the summed likelihood shrinks the weights by far less.
    assert coef == pytest.approx(TRUTH, abs=0.2)
    named = dict(zip(confidence_fit.COEFFICIENTS, coef, strict=True))
    truth = dict(zip(confidence_fit.COEFFICIENTS, TRUTH, strict=True))
    # The maximum-likelihood fit explains its data at least as well as the model that made it.
    assert confidence_fit.log_loss(named, x, right) <= confidence_fit.log_loss(truth, x, right) + 1e-3
    assert set(confidence_fit.COEFFICIENTS) <= set(RobustParams.model_fields)


def test_a_feature_that_separates_perfectly_still_gets_a_finite_weight():
    x = np.linspace(0, 1, 200)[:, None]
    coef = confidence_fit.fit_logistic(x, x[:, 0] > 0.5)
    assert np.isfinite(coef).all() and coef[1] > 20.0


def _suite(tmp_path, gen, frames=30):
    """A labels-only sequence with a robust detection table whose rows are right as drawn from the
    logistic model (the true line) or wrong (4 deg of pitch off), scored by the real scorer."""
    spec = with_overrides(load_spec("paper-plains"), frames=frames, resolution=(64, 48))
    root = tmp_path / "seq"
    seq, _ = create_or_open(root, spec, None, None)
    f = seq.frames
    x = _features(gen, len(f))
    right = gen.random(len(f)) < expit(TRUTH[0] + x @ TRUTH[1:])
    valid = gen.random(len(f)) < 0.9
    rows = []
    for i, r in enumerate(f.itertuples(index=False)):
        line = HorizonLine(r.gt_nx, r.gt_ny, r.gt_d)
        if not right[i]:
            line = HorizonLine(r.gt_nx, r.gt_ny, float(np.tan(np.arctan(r.gt_d) + np.radians(4.0))))
        cols = {"nx": line.nx, "ny": line.ny, "d": line.d, "roll_deg": line.roll_deg, "pitch_deg": line.pitch_deg}
        ok = bool(valid[i])
        rows.append({"frame": r.frame, "camera": r.camera, "valid": ok,
                     **{k: v if ok else np.nan for k, v in cols.items()},
                     "score": float(expit(-1.0 + x[i, 1])) if ok else np.nan, "runtime_s": 0.001,
                     "p_horizon": 0.9 if ok else np.nan,
                     **{c: x[i, k] if ok else np.nan for k, c in enumerate(confidence_fit.FEATURES)}})  # fmt: skip
    det = pd.DataFrame(rows)
    write_detections(detections_path(root, "robust"), det)
    write_scores(scores_path(root, "robust"), score_detections(seq, det))
    suite = tmp_path / "suite.toml"
    suite.write_text(f'name = "tiny"\n[[sequences]]\npath = "{root}"\n[[detectors]]\ndetector = "robust"\n')
    expected = valid & f["visible"].to_numpy(bool)
    return suite, x[expected], right[expected]


def test_fit_confidence_reads_a_suite_through_the_scorer(tmp_path):
    suite, x, right = _suite(tmp_path, rng(5, "confidence-fit-suite"))
    assert 20 < len(right) and 0 < right.sum() < len(right)
    out = confidence_fit.fit_confidence(suite, tmp_path)
    # The rows fitted are exactly the valid ones on visible frames, right exactly where the line was kept.
    assert out["frames"] == len(right) and out["right"] == int(right.sum()) and out["skipped"] == 0
    coef = confidence_fit.fit_logistic(x, right)
    assert [out[k] for k in confidence_fit.COEFFICIENTS] == pytest.approx(coef, abs=1e-6)
    assert 0.0 <= out["ece_after"] < out["ece_before"] <= 1.0
    assert out["detectors"] == ["robust"]


def test_a_suite_without_robust_or_without_the_columns_is_refused(tmp_path):
    suite, _, _ = _suite(tmp_path, rng(6, "confidence-fit-suite"), frames=6)
    other = tmp_path / "other.toml"
    other.write_text(suite.read_text().replace('detector = "robust"', 'detector = "ahrs-only"'))
    with pytest.raises(HorizonBenchError, match="runs no 'robust' detector"):
        confidence_fit.fit_confidence(other, tmp_path)
    det = pd.read_parquet(detections_path(tmp_path / "seq", "robust")).drop(columns=["agree"])
    write_detections(detections_path(tmp_path / "seq", "robust"), det)
    with pytest.raises(HorizonBenchError, match="no column 'agree'"):
        confidence_fit.fit_confidence(suite, tmp_path)


def test_the_command_prints_the_fit(tmp_path):
    suite, _, _ = _suite(tmp_path, rng(7, "confidence-fit-suite"))
    app = typer.Typer()
    app.command()(calibrate_confidence)
    out = CliRunner().invoke(app, [str(suite), "--data", str(tmp_path), "--json"])
    assert out.exit_code == 0, out.output
    printed, fitted = json.loads(out.output), confidence_fit.fit_confidence(suite, tmp_path)
    assert printed.keys() == fitted.keys()
    for k in (*confidence_fit.COEFFICIENTS, "frames", "right", "ece_before", "ece_after"):
        assert printed[k] == pytest.approx(fitted[k], rel=1e-12), k
    table = CliRunner().invoke(app, [str(suite), "--data", str(tmp_path)])
    assert table.exit_code == 0 and "confidence_agree = " in table.output
