import json

import cv2
import numpy as np
import pytest
from horizon_bench.core.errors import CalibrationFileError, DistortionFoldError, InvalidParameterError
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.calibration import Calibration, load_calibration, save_calibration
from horizon_bench.scenes.camera import Camera

CAM = Camera(1280, 960, 1101.25, 1099.5, 641.3, 478.9, -0.12, 0.031)


def _write_with_opencv(path, k, dist, w=1280, h=960):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", w)
    fs.write("image_height", h)
    fs.write("camera_matrix", np.asarray(k, float))
    fs.write("distortion_coefficients", np.asarray(dist, float).reshape(-1, 1))
    fs.release()


@pytest.mark.parametrize("n", [4, 5, 8, 14])
def test_reads_what_opencv_writes(tmp_path, n):
    path = tmp_path / "calib.yaml"
    dist = np.zeros(n)
    dist[:2] = [CAM.k1, CAM.k2]
    _write_with_opencv(path, CAM.matrix, dist)
    assert load_calibration(path).camera == CAM


def test_opencv_reads_what_we_write(tmp_path):
    path = save_calibration(Calibration(CAM), tmp_path / "calib.yml")
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), CAM.matrix)
    np.testing.assert_array_equal(fs.getNode("distortion_coefficients").mat().ravel(), [CAM.k1, CAM.k2, 0, 0, 0])
    assert int(fs.getNode("image_width").real()) == 1280
    assert int(fs.getNode("image_height").real()) == 960
    fs.release()
    assert load_calibration(path).camera == CAM


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_project_form_round_trip(tmp_path, suffix):
    cal = Calibration(CAM, Mount(yaw_deg=27.5, pitch_deg=-1.0, roll_deg=0.25))
    back = load_calibration(save_calibration(cal, tmp_path / f"cam{suffix}"))
    assert back.camera == CAM and back.mount == cal.mount


def test_rig_file_needs_a_camera_name(tmp_path):
    path = tmp_path / "rig.json"
    form = {**CAM.to_dict(), "mount": {"yaw_deg": 0.0}}
    path.write_text(json.dumps({"cameras": {"left": form, "right": form}}))
    with pytest.raises(CalibrationFileError, match="--camera"):
        load_calibration(path)
    assert load_calibration(path, "right").name == "right"
    with pytest.raises(CalibrationFileError, match="no camera 'middle'"):
        load_calibration(path, "middle")


@pytest.mark.parametrize(("index", "name"), [(2, "p1"), (3, "p2"), (4, "k3")])
def test_non_radial_terms_are_refused(tmp_path, index, name):
    dist = np.zeros(5)
    dist[:2] = [CAM.k1, CAM.k2]
    dist[index] = 1e-3
    path = tmp_path / "calib.yaml"
    _write_with_opencv(path, CAM.matrix, dist)
    with pytest.raises(InvalidParameterError, match=f"distortion_coefficients.{name}"):
        load_calibration(path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("image_width: 3\n", "no '%YAML:1.0' header"),
        ("%YAML:1.0\n---\nimage_width: [1, 2\n", "malformed YAML"),
        ("%YAML:1.0\n---\nimage_width: 1280\nimage_height: 960\n", "'camera_matrix' is missing"),
        (
            "%YAML:1.0\n---\nimage_width: 1280\nimage_height: 960\ncamera_matrix: !!opencv-matrix\n"
            "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 2. ]\ndistortion_coefficients: [0, 0, 0, 0]\n",
            "2 values for 3x3",
        ),
    ],
)
def test_malformed_opencv_files(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationFileError, match=match):
        load_calibration(path)


def test_bad_values_in_files_name_file_and_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("width = 1280\nheight = 960\nfx = -1.0\nfy = 1000.0\ncx = 640.0\ncy = 480.0\n")
    with pytest.raises(InvalidParameterError, match=r"bad.toml: camera.fx = -1.0"):
        load_calibration(path)
    path.write_text("width = 1280\nheight = 960\nfx = 1000.0\nfy = 1000.0\ncx = 640.0\ncy = 480.0\nk1 = -0.9\n")
    with pytest.raises(DistortionFoldError, match="folds"):
        load_calibration(path)
    path.write_text("width = 1280\nheight = \n")
    with pytest.raises(CalibrationFileError, match="malformed TOML"):
        load_calibration(path)
    with pytest.raises(CalibrationFileError, match="no such calibration file"):
        load_calibration(tmp_path / "missing.yaml")
