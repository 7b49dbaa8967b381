"""The Mitsuba 3 renderer. ``mitsuba`` is imported only where a frame is rendered.

The variant is chosen once per process: ``llvm_ad_rgb`` (vectorized, 3-5x faster) when Dr.Jit
finds an LLVM 16 or newer (Debian's ``libllvm19`` is found by itself; ``DRJIT_LIBLLVM_PATH``
names another library), else ``scalar_rgb``, with a message saying why. LLVM 14/15 are refused
up front: with them the llvm variants abort in code generation instead of failing cleanly.
"""

from __future__ import annotations

import functools
import sys

from horizon_bench.core.errors import HorizonBenchError

MIN_LLVM = 16
# How this project builds Mitsuba's scene, in sequence.json's ``renderer`` (as Blender's): bumped
# whenever a change alters the pixels. 2: distorted cameras trace their own pixels in the llvm
# variants (render/mitsuba/camera.py). 3: the buildings' faces point outwards (they rendered
# black from inside) and are shaded flat. 4: the image pass samples pixels with the
# low-discrepancy ldsampler (render/mitsuba/scene.py pixel_sampler). 5: one relief for the
# flight, trees and clouds. 6: the sea's resolved waves and whitecaps (render/wave_texture.py),
# the camera's exposure in steps of render.exposure.EV_STEP. 7: the clouds' bases shine with the
# light diffused through them (render/clouds.py underside_radiance); a camera traced in its own
# pixels gets the warp's average blur (render/mitsuba/scene.py resample_blur). 8: in a clear sky
# the sun is a light of its own (render/sun_disc.py, render/mitsuba/sun_sky_path.py), direct light
# only by default, and counts that are not a power of 4 take multijitter samples.
SCENE_REVISION = "8"
FAST_VARIANT, FALLBACK_VARIANT = "llvm_ad_rgb", "scalar_rgb"
INSTALL_HINT = (
    "the Mitsuba renderer needs the mitsuba module (Mitsuba 3.9): install it with"
    "  pip install 'horizon-bench[mitsuba]'  (make test installs it into .venv)"
)
LLVM_HINT = (
    "for the fast llvm_ad_rgb variant install LLVM 16 or newer (as root on Debian: apt-get install libllvm19)"
    " or point DRJIT_LIBLLVM_PATH at a libLLVM.so"
)


def require_mitsuba():
    """The mitsuba module, or one clear error saying how to install it."""
    try:
        import mitsuba
    except ImportError:
        raise HorizonBenchError(INSTALL_HINT) from None
    return mitsuba


def llvm_version() -> tuple[int, ...] | None:
    """The version of the libLLVM Dr.Jit loaded, or None when it found none."""
    require_mitsuba()
    import drjit as dr

    if not dr.has_backend(dr.JitBackend.LLVM):
        return None
    return tuple(dr.detail.llvm_version())


@functools.cache
def choose_variant(quiet: bool = False) -> str:
    """The variant this machine runs, set active in mitsuba; says on stderr when it falls back."""
    mi = require_mitsuba()
    found = llvm_version()
    if found is not None and found[0] >= MIN_LLVM and FAST_VARIANT in mi.variants():
        variant = FAST_VARIANT
    else:
        variant = FALLBACK_VARIANT
        why = "no libLLVM found" if found is None else f"LLVM {'.'.join(map(str, found))} is older than {MIN_LLVM}"
        if not quiet:
            print(f"mitsuba: {why}; rendering with the slower {variant} variant ({LLVM_HINT})", file=sys.stderr)
    mi.set_variant(variant)
    return variant


def renderer_info() -> dict[str, str]:
    """sequence.json's ``renderer``: name, Mitsuba's version, the variant this machine renders with
    and the project's scene revision."""
    mi = require_mitsuba()
    return {
        "name": "mitsuba",
        "version": mi.__version__,
        "variant": choose_variant(quiet=True),
        "scene_revision": SCENE_REVISION,
    }
