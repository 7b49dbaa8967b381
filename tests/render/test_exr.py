import numpy as np
from horizon_bench.render.exr import find_channel, read_layers, write_exr


def test_exr_round_trip(tmp_path):
    gen = np.random.default_rng(0)
    channels = {
        "R": gen.random((6, 8)),
        "mask": (gen.random((6, 8)) > 0.5).astype(float),
        "depth": np.full((6, 8), np.inf),
    }
    path = write_exr(tmp_path / "a" / "x.exr", channels)
    back = read_layers(path)
    for name, data in channels.items():
        np.testing.assert_array_equal(back[name], data.astype(np.float32))
    assert find_channel(back, "mask") is back["mask"]
    assert not list((tmp_path / "a").glob(".*"))  # no temporary file left behind
