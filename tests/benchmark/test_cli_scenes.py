import json

import pandas as pd
from horizon_bench.benchmark.cli import app
from horizon_bench.benchmark.cli.generate import Tier
from horizon_bench.benchmark.suite import SequenceEntry
from horizon_bench.benchmark.sweep import Sweep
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


def test_the_commands_take_the_tiers_from_scenes():
    assert tuple(t.value for t in Tier) == AHRS_TIERS
    for tier in AHRS_TIERS:
        assert SequenceEntry(preset="sea", ahrs=tier).ahrs == tier
    sweep = Sweep(name="s", sequence={"preset": "sea"}, ahrs=list(AHRS_TIERS), grid={"samples": [8]})
    assert sweep.ahrs == list(AHRS_TIERS)
    res = runner.invoke(app, ["generate", "sea", "--labels-only", "--out", "unused", "--ahrs", "custom"])
    assert res.exit_code == 2 and "paper-like" in res.output
