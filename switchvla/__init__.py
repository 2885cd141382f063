"""SwitchVLA: execution-aware task switching for vision-language-action policies."""

import logging
import os

# Headless rendering: MuJoCo picks its OpenGL platform when it is first imported, so this must
# happen before any `import mujoco`. EGL works without a display (software llvmpipe here).
os.environ.setdefault("MUJOCO_GL", "egl")

# PyOpenGL announces at import that its optional C accelerator is missing; it is not needed.
logging.getLogger("OpenGL.acceleratesupport").setLevel(logging.ERROR)

__version__ = "0.1.0"
