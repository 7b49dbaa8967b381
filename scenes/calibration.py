"""Camera calibration files: OpenCV FileStorage YAML and the project's TOML/JSON camera form.

The OpenCV form has a ``%YAML:1.0`` header, ``camera_matrix`` and ``distortion_coefficients`` as
``!!opencv-matrix`` nodes, ``image_width`` and ``image_height``. The model is k1/k2 only: any
non-zero tangential (p1, p2), k3 or higher term is refused.
The project's form holds the fields of a ``cameras`` entry of sequence.json: width, height,
fx, fy, cx, cy, k1, k2 and an optional ``mount`` table (yaw_deg, pitch_deg, roll_deg).
"""

from __future__ import annotations

import contextlib
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
import yaml
from horizon_bench.core.errors import CalibrationFileError, HorizonBenchError, InvalidParameterError
from horizon_bench.core.files import atomic_write_text
from horizon_bench.core.jsontext import json_text
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.camera import Camera

# OpenCV's order of distortion coefficients after k1, k2.
_EXTRA_TERMS = ("p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "tau_x", "tau_y")
_ALLOWED_COUNTS = (4, 5, 8, 12, 14)
# The fields of the project's camera form (a ``cameras`` entry of sequence.json).
CAMERA_FIELDS = ("width", "height", "fx", "fy", "cx", "cy", "k1", "k2", "mount")


@dataclass(frozen=True)
class Calibration:
    """A camera and its calibrated mount on the airframe (forward-looking when not given)."""

    camera: Camera
    mount: Mount = field(default_factory=Mount)
    name: str = "cam0"


@contextlib.contextmanager
def _named(source: str):
    """Prefix the file's name to the field of a parameter error raised inside."""
    try:
        yield
    except InvalidParameterError as exc:
        raise type(exc)(f"{source}: {exc.field}", exc.value, exc.allowed) from None


class _OpenCVLoader(yaml.SafeLoader):
    pass


def _opencv_matrix(loader: yaml.SafeLoader, node: yaml.Node) -> np.ndarray:
    m = loader.construct_mapping(node, deep=True)
    try:
        rows, cols = int(m["rows"]), int(m["cols"])
        data = np.array([float(x) for x in m["data"]], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise CalibrationFileError(f"an !!opencv-matrix node is malformed ({exc})") from None
    if data.size != rows * cols:
        raise CalibrationFileError(f"an !!opencv-matrix has {data.size} values for {rows}x{cols}")
    return data.reshape(rows, cols)


_OpenCVLoader.add_constructor("tag:yaml.org,2002:opencv-matrix", _opencv_matrix)


def _matrix(value: Any, key: str, source: str, flat_ok: bool = False) -> np.ndarray:
    """An entry that must be a matrix: an !!opencv-matrix node, a rectangular nested list of
    numbers, or (``flat_ok``, for coefficient vectors) a flat list of numbers."""
    rows = isinstance(value, list) and value and all(isinstance(r, list) and len(r) == len(value[0]) for r in value)
    flat = flat_ok and isinstance(value, list) and value and not any(isinstance(r, list) for r in value)
    ok = isinstance(value, np.ndarray) or rows or flat
    if flat:
        value = [value]
    if ok:
        try:
            m = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            ok = False
    if not ok or m.ndim != 2:
        raise CalibrationFileError(
            f"{source}: {key} = {value!r:.60} is not allowed: must be an !!opencv-matrix (rows, cols, dt, data)"
        )
    return m


def parse_opencv_yaml(text: str, source: str = "<text>") -> Camera:
    """Read an OpenCV FileStorage YAML calibration into a :class:`Camera`."""
    lines = text.splitlines()
    if not lines or not lines[0].startswith("%YAML"):
        raise CalibrationFileError(f"{source}: not an OpenCV FileStorage YAML file (no '%YAML:1.0' header)")
    body = "\n".join(lines[1:])
    try:
        doc = yaml.load(body, Loader=_OpenCVLoader)
    except yaml.YAMLError as exc:
        raise CalibrationFileError(f"{source}: malformed YAML: {exc}".replace("\n", " ")) from None
    except CalibrationFileError as exc:
        raise CalibrationFileError(f"{source}: {exc}") from None
    if not isinstance(doc, dict):
        raise CalibrationFileError(f"{source}: expected a mapping of calibration entries")
    for key in ("camera_matrix", "distortion_coefficients", "image_width", "image_height"):
        if key not in doc:
            raise CalibrationFileError(f"{source}: the entry '{key}' is missing")
    k = _matrix(doc["camera_matrix"], "camera_matrix", source)
    if k.shape != (3, 3):
        raise CalibrationFileError(f"{source}: camera_matrix must be 3x3, got {k.shape}")
    if k[0, 1] != 0.0 or not np.allclose(k[2], [0.0, 0.0, 1.0]) or k[1, 0] != 0.0:
        raise CalibrationFileError(f"{source}: camera_matrix must be [[fx,0,cx],[0,fy,cy],[0,0,1]] (no skew)")
    dist = _matrix(doc["distortion_coefficients"], "distortion_coefficients", source, flat_ok=True).ravel()
    if dist.size not in _ALLOWED_COUNTS:
        raise CalibrationFileError(
            f"{source}: distortion_coefficients has {dist.size} entries; OpenCV uses 4, 5, 8, 12 or 14"
        )
    for name, value in zip(_EXTRA_TERMS, dist[2:], strict=False):
        if value != 0.0:
            raise InvalidParameterError(
                f"{source}: distortion_coefficients.{name}",
                float(value),
                "must be 0: the model is radial k1/k2 only (recalibrate with those terms fixed at zero)",
            )
    with _named(source):
        return Camera(doc["image_width"], doc["image_height"], k[0, 0], k[1, 1], k[0, 2], k[1, 2], dist[0], dist[1])


def format_opencv_yaml(camera: Camera) -> str:
    """The calibration as OpenCV FileStorage YAML (readable by ``cv2.FileStorage``)."""
    k = camera.matrix.ravel()
    dist = [camera.k1, camera.k2, 0.0, 0.0, 0.0]

    def fmt(values) -> str:
        return ", ".join(repr(float(v)) for v in values)

    return (
        "%YAML:1.0\n---\n"
        f"image_width: {camera.width}\n"
        f"image_height: {camera.height}\n"
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
        f"   data: [ {fmt(k)} ]\n"
        "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n"
        f"   data: [ {fmt(dist)} ]\n"
    )


def calibration_from_dict(data: dict[str, Any], source: str, camera_name: str | None = None) -> Calibration:
    """The project's camera form, or a ``cameras`` table of several (pick one by name)."""
    name = camera_name or "cam0"
    if "cameras" in data:
        cams = data["cameras"]
        if not isinstance(cams, dict) or not cams:
            raise CalibrationFileError(f"{source}: 'cameras' must be a non-empty table")
        if camera_name is None:
            if len(cams) > 1:
                raise CalibrationFileError(f"{source}: several cameras ({', '.join(cams)}); choose one with --camera")
            name = next(iter(cams))
        if name not in cams:
            raise CalibrationFileError(f"{source}: no camera '{name}' (has {', '.join(cams)})")
        data = cams[name]
    if not isinstance(data, dict):
        raise CalibrationFileError(f"{source}: expected a table of camera fields")
    unknown_fields = sorted(set(data) - set(CAMERA_FIELDS))
    if unknown_fields:
        # A typo such as k_1 would otherwise be read as k1 = 0.
        raise CalibrationFileError(
            f"{source}: unknown camera field(s) {', '.join(unknown_fields)}; allowed: {', '.join(CAMERA_FIELDS)}"
        )
    with _named(source):
        camera = Camera.from_dict(data)
    mount_data = data.get("mount") or {}
    if not isinstance(mount_data, dict):
        raise CalibrationFileError(f"{source}: 'mount' must be a table of yaw_deg, pitch_deg, roll_deg")
    unknown = set(mount_data) - {"yaw_deg", "pitch_deg", "roll_deg"}
    if unknown:
        raise CalibrationFileError(
            f"{source}: unknown mount field(s) {', '.join(sorted(unknown))}; allowed: yaw_deg, pitch_deg, roll_deg"
        )
    with _named(source):
        mount = Mount(**mount_data)
    return Calibration(camera, mount, name)


def calibration_to_dict(cal: Calibration) -> dict[str, Any]:
    """The project's camera form of ``cal``."""
    return {**cal.camera.to_dict(), "mount": cal.mount.to_dict()}


def load_calibration(path: str | Path, camera_name: str | None = None) -> Calibration:
    """Read a calibration file by extension: .yaml/.yml (OpenCV), .toml or .json (project form)."""
    p = Path(path)
    if not p.is_file():
        raise CalibrationFileError(f"{p}: no such calibration file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationFileError(f"{p}: cannot be read ({exc})") from None
    suffix = p.suffix.lower()
    try:
        if suffix in (".yaml", ".yml"):
            return Calibration(parse_opencv_yaml(text, str(p)), Mount(), camera_name or "cam0")
        if suffix == ".toml":
            return calibration_from_dict(tomllib.loads(text), str(p), camera_name)
        if suffix == ".json":
            return calibration_from_dict(json.loads(text), str(p), camera_name)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise CalibrationFileError(f"{p}: malformed {suffix[1:].upper()}: {exc}") from None
    except HorizonBenchError:
        raise
    raise CalibrationFileError(f"{p}: unknown calibration format '{suffix}' (use .yaml/.yml, .toml or .json)")


def save_calibration(cal: Calibration, path: str | Path) -> Path:
    """Write a calibration atomically, in the format its extension names."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in (".yaml", ".yml"):
        if cal.mount != Mount():
            raise CalibrationFileError(f"{p}: OpenCV YAML has no place for a mount; use .toml or .json")
        return atomic_write_text(p, format_opencv_yaml(cal.camera))
    if suffix == ".toml":
        return atomic_write_text(p, tomli_w.dumps(calibration_to_dict(cal)))
    if suffix == ".json":
        return atomic_write_text(p, json_text(calibration_to_dict(cal), indent=2) + "\n")
    raise CalibrationFileError(f"{p}: unknown calibration format '{suffix}' (use .yaml/.yml, .toml or .json)")
