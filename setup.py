"""The import names: the top-level folders ``scenes``, ``render``, ``detector`` and ``benchmark``
install as ``horizon_bench.scenes`` and so on, so that they cannot collide with other packages."""

from setuptools import find_packages, setup

FOLDERS = ("scenes", "render", "detector", "benchmark")
found = find_packages(include=[f"{f}*" for f in FOLDERS])
setup(
    packages=[f"horizon_bench.{p}" for p in found],
    package_dir={f"horizon_bench.{f}": f for f in FOLDERS},
)
