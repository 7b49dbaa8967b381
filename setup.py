"""The import names: the top-level folders ``scenes``, ``render``, ``detector`` and ``benchmark``
install as ``horizon_bench.scenes`` and so on, so that they cannot collide with other packages."""

from setuptools import find_namespace_packages, setup

FOLDERS = ("core", "scenes", "render", "detector", "benchmark")
# Namespace packages too: the data folders (presets, cameras, fixed-point formats) have no __init__.py.
found = find_namespace_packages(include=[f"{f}*" for f in FOLDERS], exclude=["*__pycache__"])
setup(
    packages=[f"horizon_bench.{p}" for p in found],
    package_dir={f"horizon_bench.{f}": f for f in FOLDERS},
)
