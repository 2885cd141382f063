"""SwitchVLA: execution-aware task switching for vision-language-action policies."""

import os

# Headless rendering: MuJoCo picks its OpenGL platform when it is first imported, so this must
# happen before any `import mujoco`. EGL works without a display (software llvmpipe here).
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
