"""SAPIEN's BRDF lookup table, read from a file instead of computed by each process's first picture.

Every SAPIEN shader pack, ManiSkill's "minimal" one included, samples a split-sum BRDF lookup
table (``samplerBRDFLUT``: 512 x 512 texels, R16G16 half floats, from svulkan2's
``brdf_lut.comp``, 1024 GGX samples per texel).  When a camera has no texture of that name,
svulkan2 generates the table the first time the process renders.  On llvmpipe, pinned to one
thread, that compute dispatch costs 7-18 s (Zen 5, Zen 3), and every rendering process pays
it: each ``keyposes@`` and ``val_keyposes@`` stage, each evaluation worker, the oracle.

``BRDF_LUT_FILE`` holds the table exactly as svulkan2 makes it (read back texel by texel by
:func:`default_lut_from_sapien`), and :func:`install_brdf_lut` binds it to a camera as its
"BRDFLUT" texture, which svulkan2 then uses instead of generating its own.  Pictures are the same
to the bit (``tests/sim/test_brdf_lut.py`` renders both ways).  ``python -m hypertasr.sim.brdf_lut``
checks the file against this machine's SAPIEN (``--write`` regenerates it).
"""

from __future__ import annotations

import argparse
import functools
import logging
import shutil
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["BRDF_LUT_FILE", "LUT_SIZE", "brdf_lut_texture", "default_lut_from_sapien", "install_brdf_lut",
           "load_brdf_lut"]

log = logging.getLogger(__name__)
_refused = False
"""Set when a render backend refused the table: it is not offered again in this process."""

BRDF_LUT_FILE = Path(__file__).with_name("brdf_lut_512.npz")
LUT_SIZE = 512
"""svulkan2's default table size (``SVResourceManager::getDefaultBRDFLUT``)."""

_FETCH_MAIN = """void main() {
  outColor = vec4(texelFetch(samplerBRDFLUT, ivec2(gl_FragCoord.xy), 0).rg, 0.0, 1.0);
}
"""


def load_brdf_lut(path: str | Path = BRDF_LUT_FILE) -> np.ndarray:
    """The table (512, 512, 2) float16, indexed [dotNV texel, roughness texel, (scale, bias)]."""
    with np.load(path) as f:
        lut = f["lut"]
    if lut.shape != (LUT_SIZE, LUT_SIZE, 2) or lut.dtype != np.float16:
        raise ValueError(f"{path}: expected a ({LUT_SIZE}, {LUT_SIZE}, 2) float16 table, got {lut.shape} {lut.dtype}")
    return lut


@functools.lru_cache(maxsize=1)
def brdf_lut_texture():
    """The table as a SAPIEN texture, one per process, made on first use: after ManiSkill has
    chosen the render device (a texture made before it would open a second one)."""
    import sapien

    # svulkan2's own table samples linearly with clamp-to-edge addressing and one mip level.
    return sapien.render.RenderTexture(load_brdf_lut(), 2, "R16G16Sfloat", 1, "linear", "edge")


def install_brdf_lut(cameras) -> None:
    """Bind the table to each of ``cameras`` (ManiSkill ``Camera`` sensors) as "BRDFLUT".

    The table only saves time.  A render backend that refuses it (only llvmpipe is tested) keeps
    the table svulkan2 computes itself; the refusal is logged once and the table not offered again."""
    global _refused
    if _refused:
        return
    try:
        for camera in cameras:
            for render_camera in camera.camera._render_cameras:
                render_camera.set_texture("BRDFLUT", brdf_lut_texture())
    except (RuntimeError, TypeError) as e:
        _refused = True
        log.warning("the stored BRDF table was refused (%s); svulkan2 will compute its own", e)



def default_lut_from_sapien() -> np.ndarray:
    """svulkan2's own table on this machine, read back exactly: a 512 x 512 camera whose shader is
    ManiSkill's "minimal" pack with a composite pass that writes each texel's value into a float
    picture.  It sets the process's "Color" picture format, so run it in a process of its own."""
    import sapien

    src = Path(sapien.__file__).parent / "vulkan_shader"
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copytree(src / "common", Path(tmp) / "common")
        pack = Path(tmp) / "fetch"
        shutil.copytree(src / "minimal", pack)
        frag = (pack / "composite0.frag").read_text()
        (pack / "composite0.frag").write_text(frag[: frag.index("void main()")] + _FETCH_MAIN)
        sapien.render.set_picture_format("Color", "r32g32b32a32sfloat")
        scene = sapien.Scene()
        entity = sapien.Entity()
        camera = sapien.render.RenderCameraComponent(LUT_SIZE, LUT_SIZE, str(pack))
        entity.add_component(camera)
        scene.add_entity(entity)
        scene.update_render()
        camera.take_picture()
        picture = camera.get_picture("Color")[..., :2]
    lut = picture.astype(np.float16)
    if not np.array_equal(lut.astype(np.float32), picture):
        raise RuntimeError("the BRDF table read back holds values that are not half floats")
    return lut


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hypertasr.sim.brdf_lut", description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help=f"rewrite {BRDF_LUT_FILE.name} from this machine's SAPIEN")
    args = parser.parse_args(argv)
    lut = default_lut_from_sapien()
    if args.write:
        np.savez_compressed(BRDF_LUT_FILE, lut=lut)
        print(f"wrote {BRDF_LUT_FILE}")
        return 0
    same = np.array_equal(lut, load_brdf_lut())
    print(f"{BRDF_LUT_FILE.name}: {'the same as' if same else 'DIFFERENT from'} this machine's SAPIEN table")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
