"""The stored BRDF table is SAPIEN's own, the cameras use it, and the suite's pictures are the same
to the bit with it as with the table svulkan2 would generate.

Each render runs in a fresh process: svulkan2 makes its table once per process, and reading it
back changes the process's picture format."""

import hashlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from hypertasr.sim import brdf_lut
from hypertasr.sim.brdf_lut import BRDF_LUT_FILE, LUT_SIZE, load_brdf_lut

pytestmark = pytest.mark.sim

# A shiny sphere under a grey environment map, where the table shapes the specular light (the
# suite's scenes have no environment map, so there it changes no pixel).  Modes: "stored" binds
# the stored table, "zero" an all-zero one, "sapien" none (svulkan2 generates its own).
_SPHERE = textwrap.dedent("""
    import hashlib, sys, tempfile
    from pathlib import Path
    import cv2, numpy as np, sapien
    import hypertasr.sim.brdf_lut as lut
    mode = sys.argv[1]
    tmp = Path(tempfile.mkdtemp())
    faces = [str(tmp / f"{i}.png") for i in range(6)]
    for f in faces:
        cv2.imwrite(f, np.full((16, 16, 3), 200, np.uint8))
    scene = sapien.Scene()
    scene.set_environment_map_from_files(*faces)
    material = sapien.render.RenderMaterial(base_color=[0.8, 0.3, 0.2, 1], metallic=0.5, roughness=0.3)
    builder = scene.create_actor_builder()
    builder.add_sphere_visual(radius=0.2, material=material)
    builder.build_kinematic(name="sphere")
    camera = sapien.render.RenderCameraComponent(64, 64, str(Path(sapien.__file__).parent / "vulkan_shader" / "minimal"))
    entity = sapien.Entity()
    entity.add_component(camera)
    entity.set_pose(sapien.Pose([-1, 0, 0]))
    scene.add_entity(entity)
    if mode == "zero":
        lut.load_brdf_lut = lambda: np.zeros((lut.LUT_SIZE, lut.LUT_SIZE, 2), np.float16)
    if mode != "sapien":
        camera.set_texture("BRDFLUT", lut.brdf_lut_texture())
    scene.update_render()
    camera.take_picture()
    print(hashlib.md5(camera.get_picture("Color").tobytes()).hexdigest())
""")

# Three suite tasks (stack_cube carries a hand camera too) at the stage image size, resets that
# rebuild the scene included: one md5 over every camera's RGB, depth and segmentation.
_SUITE = textwrap.dedent("""
    import hashlib, sys
    import hypertasr.sim.base as base
    if sys.argv[1] == "sapien":
        base.install_brdf_lut = lambda cameras: None
    from hypertasr.sim.base import front_picture
    from hypertasr.sim.make import make_env
    h = hashlib.md5()
    for task in ("stack_cube", "place_sphere", "pull_cube_tool"):
        env = make_env(task, render=True, image_size=256)
        for seed in (0, 1):
            env.reset(seed=seed, options={"reconfigure": True})
            for name in env.unwrapped.scene.sensors:
                cam, _ = front_picture(env.unwrapped, name)
                for key in ("rgb", "depth", "segmentation"):
                    h.update(cam[key].numpy().tobytes())
        env.close()
    print(h.hexdigest())
""")


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=600)


def _digests(script: str, modes: tuple[str, ...]) -> dict[str, str]:
    out = {}
    for mode in modes:
        r = _run("-c", script, mode)
        assert r.returncode == 0, f"{mode}: {r.stderr[-2000:]}"
        out[mode] = r.stdout.split()[-1]
        assert len(out[mode]) == len(hashlib.md5().hexdigest()), r.stdout
    return out


def test_stored_table_shape():
    lut = load_brdf_lut()
    assert lut.shape == (LUT_SIZE, LUT_SIZE, 2) and lut.dtype == np.float16
    assert np.isfinite(lut).all() and lut.min() >= 0


def test_load_rejects_a_wrong_table(tmp_path):
    bad = tmp_path / "lut.npz"
    np.savez_compressed(bad, lut=np.zeros((LUT_SIZE, LUT_SIZE, 2), np.float32))
    with pytest.raises(ValueError, match="float16"):
        load_brdf_lut(bad)


class _Refusing:
    """A ManiSkill camera stand-in whose one render camera refuses every texture."""

    def __init__(self):
        self.calls = 0
        self.camera = self
        self._render_cameras = [self]

    def set_texture(self, name, texture):
        self.calls += 1
        raise RuntimeError("not on this backend")


def test_a_refused_table_is_logged_once_and_not_offered_again(monkeypatch, caplog):
    monkeypatch.setattr(brdf_lut, "_refused", False)
    monkeypatch.setattr(brdf_lut, "brdf_lut_texture", lambda: object())
    cam = _Refusing()
    brdf_lut.install_brdf_lut([cam])
    brdf_lut.install_brdf_lut([cam])
    assert cam.calls == 1
    assert [r.levelname for r in caplog.records] == ["WARNING"] and "refused" in caplog.text


def test_stored_table_is_sapiens_own():
    r = _run("-m", "hypertasr.sim.brdf_lut")
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{BRDF_LUT_FILE.name}: the same as" in r.stdout


def test_cameras_use_the_bound_table():
    d = _digests(_SPHERE, ("stored", "sapien", "zero"))
    assert d["zero"] != d["sapien"], "a bound table does not reach the picture"
    assert d["stored"] == d["sapien"]


def test_suite_pictures_are_the_same_with_the_stored_table():
    d = _digests(_SUITE, ("stored", "sapien"))
    assert d["stored"] == d["sapien"]
