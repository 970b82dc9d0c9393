"""`make doctor`: versions, the Vulkan driver, and one rendered RGB-D frame."""

from __future__ import annotations

import glob
import importlib.metadata as md
import platform
import shutil
import subprocess

PACKAGES = ("torch", "numpy", "sapien", "mani-skill", "mplib", "dvc", "dvclive", "opencv-python")


def _mesa_version() -> str:
    if shutil.which("dpkg-query") is None:
        return "unknown (no dpkg-query)"
    r = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "mesa-vulkan-drivers"], capture_output=True, text=True)
    return r.stdout.strip() or "not installed"


def vulkan_report() -> list[str]:
    icds = sorted(glob.glob("/usr/share/vulkan/icd.d/*.json") + glob.glob("/etc/vulkan/icd.d/*.json"))
    return [f"mesa-vulkan-drivers: {_mesa_version()} (need >= 24.3 for VK_KHR_external_semaphore_fd)",
            f"Vulkan ICDs: {', '.join(icds) or 'none found'}"]


def doctor() -> int:
    print(f"python {platform.python_version()} on {platform.machine()}")
    for name in PACKAGES:
        try:
            print(f"{name} {md.version(name)}")
        except md.PackageNotFoundError:
            print(f"{name} MISSING")
    for line in vulkan_report():
        print(line)
    try:  # imported here: a broken simulator install is what doctor reports, not a crash
        import sapien

        print("sapien render devices:\n" + str(sapien.render.get_device_summary()).strip())
        from hypertasr.data.keyposes import FrameRenderer

        r = FrameRenderer("pick_cube", 64)
        r.reset(seed=0)
        out = r.render(r.env.unwrapped.get_state_dict())
        r.close()
    except Exception as exc:  # doctor reports, it does not crash
        print(f"RENDER FAILED: {type(exc).__name__}: {exc}")
        print("Software Vulkan needs Mesa >= 24.3 (Debian 12: bookworm-backports' mesa-vulkan-drivers); "
              "run `make setup`.")
        return 1
    rgb, depth = out["rgb"], out["depth"]
    print(f"rendered front RGB-D: rgb {rgb.shape} {rgb.dtype} mean {rgb.mean():.1f}, "
          f"depth {depth.shape} range [{depth[depth > 0].min():.3f}, {depth.max():.3f}] m")
    print("doctor: ok")
    return 0
