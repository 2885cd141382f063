"""A banner under the camera strip of a video frame: what the policy decided at that step.

The behavior mode is a coloured box (forward green, rollback orange, advance blue) so a switch
is visible at a glance; the contact prediction is a bar with the threshold marked, filled red
when the policy believes the gripper holds its object.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from switchvla.policies.interface import BEHAVIORS

BEHAVIOR_COLORS = {"forward": (46, 160, 67), "rollback": (230, 126, 34), "advance": (52, 120, 220)}
BANNER_HEIGHT = 44
BACKGROUND = (24, 24, 24)
TEXT = (235, 235, 235)


def behavior_name(behavior: int) -> str:
    if not 0 <= behavior < len(BEHAVIORS):
        raise ValueError(f"behavior {behavior}; valid: 0..{len(BEHAVIORS) - 1} ({BEHAVIORS})")
    return BEHAVIORS[behavior]


def annotate(
    frame: np.ndarray,
    *,
    time_s: float,
    instruction: str,
    behavior: int,
    contact_probability: float,
    contact_threshold: float = 0.5,
    filter_active: bool = False,
    scale: int = 1,
) -> np.ndarray:
    """`frame` (H, W, 3) uint8, enlarged `scale` times, with a banner of BANNER_HEIGHT rows
    added below it (the policy sees small images; a viewer wants them larger)."""
    if scale < 1:
        raise ValueError(f"scale must be at least 1, got {scale}")
    image = Image.fromarray(np.ascontiguousarray(frame, dtype=np.uint8))
    if scale > 1:
        image = image.resize((image.width * scale, image.height * scale), Image.BILINEAR)
    width, height = image.size
    canvas = Image.new("RGB", (width, height + BANNER_HEIGHT), BACKGROUND)
    canvas.paste(image, (0, 0))
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default()
    top = height + 3
    name = behavior_name(behavior)
    draw.rectangle((4, top, 78, top + 16), fill=BEHAVIOR_COLORS[name])
    draw.text((8, top + 3), name.upper(), fill=(255, 255, 255), font=font)
    bar_left, bar_right = 84, 84 + 80
    probability = float(np.clip(contact_probability, 0.0, 1.0))
    in_contact = probability >= contact_threshold
    draw.rectangle((bar_left, top, bar_right, top + 16), outline=TEXT)
    fill = (200, 50, 50) if in_contact else (120, 120, 120)
    draw.rectangle(
        (bar_left, top, bar_left + int(probability * (bar_right - bar_left)), top + 16), fill=fill
    )
    mark = bar_left + int(contact_threshold * (bar_right - bar_left))
    draw.line((mark, top, mark, top + 16), fill=TEXT)
    draw.text((bar_right + 6, top + 3), f"contact {probability:.2f}", fill=TEXT, font=font)
    status = f"t {time_s:5.1f} s" + ("  filter active" if filter_active else "")
    draw.text((max(bar_right + 96, width - 130), top + 3), status, fill=TEXT, font=font)
    draw.text((6, top + 22), instruction[: max(10, width // 6)], fill=TEXT, font=font)
    return np.asarray(canvas)
