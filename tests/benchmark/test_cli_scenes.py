import json

import pandas as pd
from horizon_bench.benchmark.cli import app
from horizon_bench.benchmark.cli.options import Tier
from horizon_bench.benchmark.suite import SequenceEntry
from horizon_bench.benchmark.sweeps.grid import GridSweep
from horizon_bench.scenes.spec import AHRS_TIERS
from typer.testing import CliRunner

runner = CliRunner()


def test_generate_labels_only_is_deterministic_and_idempotent(tmp_path):
    args = ["generate", "sea", "--labels-only", "--frames", "6", "--resolution", "64x48"]
    a, b = tmp_path / "a", tmp_path / "b"
    assert runner.invoke(app, [*args, "--out", str(a)]).exit_code == 0
    assert runner.invoke(app, [*args, "--out", str(b)]).exit_code == 0
    assert (a / "frames.parquet").read_bytes() == (b / "frames.parquet").read_bytes()
    meta = json.loads((a / "sequence.json").read_text())
    assert meta["schema"] == 1 and meta["seed"] == 11 and meta["renderer"]["name"] == "labels-only"
    assert set(meta["cameras"]) == {"cam0", "cam1"} and "mount_true" in meta["cameras"]["cam0"]
    assert meta["world"]["earth"] == "spherical"
    assert len(pd.read_parquet(a / "frames.parquet")) == 12
    again = runner.invoke(app, [*args, "--out", str(a)])
    assert again.exit_code == 0 and "nothing to do" in again.output
    other = runner.invoke(app, [*args, "--out", str(a), "--seed", "3"])
    assert other.exit_code != 0 and "different sequence" in str(other.exception)


def test_ahrs_override_changes_the_prior(tmp_path):
    base = ["generate", "sea", "--labels-only", "--frames", "4", "--resolution", "32x24"]
    runner.invoke(app, [*base, "--out", str(tmp_path / "t")])
    runner.invoke(app, [*base, "--out", str(tmp_path / "p"), "--ahrs", "poor"])
    t = pd.read_parquet(tmp_path / "t" / "frames.parquet")
    p = pd.read_parquet(tmp_path / "p" / "frames.parquet")
    assert (t.roll_deg == p.roll_deg).all() and not (t.ahrs_roll_deg == p.ahrs_roll_deg).all()


def test_scene_validate_and_show(tmp_path):
    ok = runner.invoke(app, ["scene", "validate", "hills"])
    assert ok.exit_code == 0 and "valid" in ok.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text("frames = 10\n[sky]\nhaze_visibility_km = -1\n")
    res = runner.invoke(app, ["scene", "validate", str(bad)])
    assert res.exit_code != 0 and "sky.haze_visibility_km = -1" in str(res.exception)
    png = tmp_path / "flight.png"
    shown = runner.invoke(app, ["scene", "show", "aggressive", "--out", str(png)])
    assert shown.exit_code == 0, shown.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "AHRS" in shown.stdout


def test_the_commands_take_the_tiers_from_scenes(tmp_path):
    """``generate --ahrs``, a suite's and a sweep's ``ahrs`` take exactly the tiers that have a
    parameter set (scenes.ahrs_model.TIERS); anything else is refused naming the field and them."""
    import re

    import pytest
    from horizon_bench.scenes.ahrs_model import TIERS
    from pydantic import ValidationError

    tiers = list(TIERS)
    assert AHRS_TIERS == tuple(tiers)  # the spec names the tiers that have parameters, in order
    # The command line refuses a tier without a parameter set, listing the others in their order.
    res = runner.invoke(app, ["generate", "sea", "--labels-only", "--out", str(tmp_path / "x"), "--ahrs", "custom"])
    shown = re.sub(r"[\s│]+", " ", res.output)
    assert res.exit_code == 2 and "'--ahrs'" in shown, res.output
    assert "'custom' is not one of " + ", ".join(f"'{t}'" for t in tiers) + "." in shown, shown
    assert not (tmp_path / "x").exists()
    # Each of its choices reaches the sequence as that tier (the value, not the Python name).
    for choice in Tier:
        out = tmp_path / choice.value
        res = runner.invoke(app, ["generate", "sea", "--labels-only", "--frames", "1", "--resolution", "32x24",
                                  "--out", str(out), "--ahrs", choice.value])  # fmt: skip
        assert res.exit_code == 0, res.output
        assert json.loads((out / "sequence.json").read_text())["spec"]["ahrs"]["tier"] == choice.value
    # A suite's sequence and a sweep refuse it too, naming the field and the tiers allowed.
    allowed = "Input should be " + ", ".join(f"'{t}'" for t in tiers[:-1]) + f" or '{tiers[-1]}'"
    with pytest.raises(ValidationError, match=re.escape(f"ahrs\n  {allowed}")):
        SequenceEntry(preset="sea", ahrs="custom")
    with pytest.raises(ValidationError, match=re.escape(f"ahrs.1\n  {allowed}")):
        GridSweep(name="s", sequence={"preset": "sea"}, ahrs=["good", "custom"], grid={"samples": [8]})
