"""The camera in Blender: world and camera axes, the pinhole intrinsics of an overscan, the pose."""

from __future__ import annotations

import numpy as np
from horizon_bench.render.warp import Overscan
from horizon_bench.scenes.attitude import ENU_FROM_NED, Mount

# NED vectors to Blender world vectors: Blender's world is the z-up one of scenes.attitude.
BLENDER_FROM_NED = ENU_FROM_NED
# OpenCV camera axes (x right, y down, z forward) to Blender camera axes (x right, y up, -z forward).
BLENDER_CAM_FROM_CV = np.diag([1.0, -1.0, -1.0])
SENSOR_WIDTH_MM = 36.0


def new_camera(bpy, scene):
    data = bpy.data.cameras.new("camera")
    data.clip_start = 0.05
    data.clip_end = 1e9
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = SENSOR_WIDTH_MM
    camera = bpy.data.objects.new("camera", data)
    scene.collection.objects.link(camera)
    scene.camera = camera
    return camera


def camera_matrix(position_ned: np.ndarray, world_from_body: np.ndarray, mount: Mount) -> np.ndarray:
    """The camera's 4x4 world matrix in Blender axes."""
    m = np.eye(4)
    m[:3, :3] = BLENDER_FROM_NED @ world_from_body @ mount.body_from_camera() @ BLENDER_CAM_FROM_CV
    m[:3, 3] = BLENDER_FROM_NED @ np.asarray(position_ned, float)
    return m


def set_matrix(obj, m: np.ndarray) -> None:
    from mathutils import Matrix

    obj.matrix_world = Matrix(m.tolist())


def set_intrinsics(scene, camera, over: Overscan) -> None:
    """Intrinsics of the pinhole render: focal length and principal point via lens and shift."""
    cam = camera.data
    scene.render.resolution_x = over.width
    scene.render.resolution_y = over.height
    cam.lens = over.f * cam.sensor_width / over.width
    big = max(over.width, over.height)
    cam.shift_x = (over.width / 2.0 - (over.cx + 0.5)) / big
    cam.shift_y = ((over.cy + 0.5) - over.height / 2.0) / big
