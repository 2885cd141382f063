"""Offscreen rendering of several cameras per step with one framebuffer read.

With software OpenGL (llvmpipe through EGL) the fixed cost of a frame dominates at small image
sizes, and every `glReadPixels` waits for the whole pipeline. Rendering all cameras side by
side into one framebuffer and reading it once costs about a third less than one renderer call
per camera (measured by `python -m switchvla.bench sim`).
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco.gl_context import GLContext


def configure_fast_visuals(spec: mujoco.MjSpec, width: int, height: int) -> None:
    """Visual quality settings that matter for speed under software rendering: no shadows,
    no multisampling, coarse tessellation of primitive shapes (drawn in immediate mode)."""
    quality = spec.visual.quality
    quality.shadowsize = 0
    quality.offsamples = 0
    quality.numslices = 12
    quality.numstacks = 6
    quality.numquads = 1
    spec.visual.global_.offwidth = width
    spec.visual.global_.offheight = height


class MultiCameraRenderer:
    """Renders fixed cameras of a model into (H, W, 3) uint8 images."""

    def __init__(self, model: mujoco.MjModel, cameras: tuple[str, ...], height: int, width: int):
        self.model, self.cameras, self.height, self.width = model, cameras, height, width
        total_width = width * len(cameras)
        if total_width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise ValueError(
                f"offscreen buffer {model.vis.global_.offwidth}x{model.vis.global_.offheight} "
                f"smaller than {len(cameras)} images of {width}x{height}"
            )
        self._gl = GLContext(total_width, height)
        self._gl.make_current()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._scene = mujoco.MjvScene(model, maxgeom=2000)
        self._option = mujoco.MjvOption()
        self._perturb = mujoco.MjvPerturb()
        self._cameras = []
        for name in cameras:
            camera = mujoco.MjvCamera()
            camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
            camera.fixedcamid = model.camera(name).id
            self._cameras.append(camera)
        self._buffer = np.empty((height, total_width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData) -> dict[str, np.ndarray]:
        self._gl.make_current()
        for slot, camera in enumerate(self._cameras):
            mujoco.mjv_updateScene(
                self.model,
                data,
                self._option,
                self._perturb,
                camera,
                mujoco.mjtCatBit.mjCAT_ALL,
                self._scene,
            )
            viewport = mujoco.MjrRect(slot * self.width, 0, self.width, self.height)
            mujoco.mjr_render(viewport, self._scene, self._context)
        full = mujoco.MjrRect(0, 0, self._buffer.shape[1], self.height)
        mujoco.mjr_readPixels(self._buffer, None, full, self._context)
        image = self._buffer[::-1]  # OpenGL rows start at the bottom
        return {
            name: image[:, slot * self.width : (slot + 1) * self.width].copy()
            for slot, name in enumerate(self.cameras)
        }

    def close(self) -> None:
        if self._gl is not None:
            self._context.free()
            self._gl.free()
            self._gl = None
