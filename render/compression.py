"""The camera's encoder: the 8-bit image compressed as a camera compresses it, decoded back.

``jpeg`` at ``jpeg_quality`` (1-100) through OpenCV's libjpeg, baseline with 4:2:0 chroma for
colour (OpenCV's default); ``h264`` at ``h264_crf`` (0-51) through PyAV's libx264, each image a
single intra-coded frame (an I-frame alone: inter-frame coding would make an image depend on the
frames before it, which a chunked, parallel, resumable render does not have in one process), one
encoder thread so the bits are the same on every machine. Colour goes to H.264 as 4:2:0 YUV
(swscale's default matrix, both ways); an odd width or height is padded by its edge to the even
size 4:2:0 needs and cropped after decoding. Monochrome is coded as grey (4:0:0) by both.
"""

from __future__ import annotations

from fractions import Fraction

import av
import cv2
import numpy as np

X264_PRESET = "medium"


def encode(image8: np.ndarray, kind: str, quality: int) -> bytes:
    """The encoded bytes of a uint8 image (H, W) grey or (H, W, 3) R, G, B; ``quality`` is the
    JPEG quality or the H.264 CRF."""
    if kind == "jpeg":
        # OpenCV encodes B, G, R (cvtColor swaps the channels, as a reversed copy would, faster)
        img = np.ascontiguousarray(image8)
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if img.ndim == 3 else img
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        return buf.tobytes()
    if kind == "h264":
        return _encode_h264(image8, int(quality))
    raise ValueError(f"compression = {kind!r} is not allowed: one of none, jpeg, h264")


def decode(data: bytes, kind: str, shape: tuple[int, ...]) -> np.ndarray:
    """The uint8 image of ``shape`` (H, W) or (H, W, 3) R, G, B that ``encode`` made ``data`` from."""
    if kind == "jpeg":
        flags = cv2.IMREAD_COLOR if len(shape) == 3 else cv2.IMREAD_GRAYSCALE
        img = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB) if len(shape) == 3 else img
    elif kind == "h264":
        ctx = av.CodecContext.create("h264", "r")
        ctx.thread_count = 1
        frames = list(ctx.decode(av.Packet(data))) + list(ctx.decode(None))
        if len(frames) != 1:
            raise RuntimeError(f"an H.264 image decoded to {len(frames)} frames, expected 1")
        img = frames[0].to_ndarray(format="rgb24") if len(shape) == 3 else _luma_plane(frames[0])
        img = img[: shape[0], : shape[1]]
    else:
        raise ValueError(f"compression = {kind!r} is not allowed: one of none, jpeg, h264")
    return np.ascontiguousarray(img)


def compress(image8: np.ndarray, kind: str, quality: int) -> np.ndarray:
    """``image8`` after the camera's encoder and a decoder (same shape, uint8)."""
    return decode(encode(image8, kind, quality), kind, image8.shape)


def _luma_plane(frame: av.VideoFrame) -> np.ndarray:
    # A 4:0:0 stream decodes as 4:2:0 with flat chroma; its Y plane is the grey image as coded
    # (a conversion to "gray" would stretch video range to full range).
    if frame.format.name == "gray":
        return frame.to_ndarray()
    plane = frame.planes[0]
    rows = np.frombuffer(plane, np.uint8).reshape(plane.height, plane.line_size)
    return rows[:, : plane.width]


def _encode_h264(image8: np.ndarray, crf: int) -> bytes:
    h, w = image8.shape[:2]
    pad = ((0, h % 2), (0, w % 2)) + (((0, 0),) if image8.ndim == 3 else ())
    img = np.ascontiguousarray(np.pad(image8, pad, mode="edge"))
    colour = img.ndim == 3
    ctx = av.CodecContext.create("libx264", "w")
    ctx.width, ctx.height = img.shape[1], img.shape[0]
    ctx.pix_fmt = "yuv420p" if colour else "gray"
    ctx.time_base = Fraction(1, 25)
    ctx.thread_count = 1
    ctx.options = {"crf": str(crf), "preset": X264_PRESET, "x264-params": "keyint=1:threads=1"}
    frame = av.VideoFrame.from_ndarray(img, format="rgb24" if colour else "gray")
    if colour:
        frame = frame.reformat(format="yuv420p")
    frame.pts = 0
    packets = list(ctx.encode(frame)) + list(ctx.encode(None))
    return b"".join(bytes(p) for p in packets)
