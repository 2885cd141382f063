"""Contact labels from a vision-language model looking at the acting arm's wrist camera.

The paper's pipeline (appendix "Contact State Label Acquisition"): frames at 1/3 Hz from the
wrist camera of the arm the task uses, each sent with a fixed system prompt and a user
instruction naming the task's target object; answers '1'/'0'; the gripper's opening removes
false positives (no contact while open or shut on nothing); then nearest-neighbour imputation
and a sliding-window mode filter. An answer whose text is not exactly '0' or '1' is dropped and
the frame is filled by imputation like any unsampled one (a `VLMError` when no answer is a
label); an answer that is not one well-formed chat completion, a redirect, or a plain http
endpoint not explicitly allowed is a `VLMError` or `ConfigError` (`vlm_client`).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from switchvla.data.episode import EpisodeRecord
from switchvla.labeling.base import DEFAULT_ARMS, LabelingError, acting_arm, gripper_column
from switchvla.labeling.gripper import GripperHeuristic
from switchvla.labeling.imputation import densify, sample_frames
from switchvla.labeling.png import png_data_url
from switchvla.labeling.vlm_client import ChatClient, VLMError, check_endpoint, parse_binary_answer

SYSTEM_PROMPT = (
    "You are an expert in analyzing images from robotic arm grasping operations. You will "
    "receive an image from the hand-eye camera. Your task is to analyze this image according to "
    "the specific conditions provided by the user and determine if those conditions are met. "
    "Return '1' if the conditions are satisfied and '0' if they are not. Do not provide any "
    "additional explanation."
)
USER_PROMPT = (
    "Analyze the provided image and determine whether:\n"
    "- The robotic gripper has grasped/touched {target} or its edge (return 1)\n"
    "- The gripper is visibly closed (return 1)\n"
    "- Neither condition is met (return 0)"
)


@dataclass(frozen=True)
class VLMConfig:
    endpoint: str = "https://api.openai.com/v1/chat/completions"
    model: str = "gpt-4o"
    api_key_env: str | None = "OPENAI_API_KEY"  # the key is read from here, never stored
    timeout_s: float = 30.0
    max_retries: int = 3
    retry_backoff_s: float = 2.0
    concurrency: int = 4  # requests in flight per episode
    temperature: float = 0.0
    max_tokens: int | None = 1
    sample_hz: float = 1 / 3
    window: int = 31
    eliminate_with_gripper: bool = True  # a '1' where the gripper cannot hold anything -> 0
    refine_with_gripper: bool = True  # and the dense labels too, frame by frame
    camera_template: str = "{arm}_wrist"
    system_prompt: str = SYSTEM_PROMPT
    user_prompt: str = USER_PROMPT  # {target}: the task's target object, underscores as spaces
    gripper: GripperHeuristic = field(default_factory=GripperHeuristic)
    #: Accept a plain http:// endpoint (a local server); off, only https:// is (`vlm_client`).
    allow_insecure_http: bool = False

    def __post_init__(self) -> None:
        check_endpoint(self.endpoint, self.allow_insecure_http)  # before the key is looked up

    def client(self) -> ChatClient:
        key = None
        if self.api_key_env:
            key = os.environ.get(self.api_key_env)
            if not key:
                raise LabelingError(
                    f"set the environment variable {self.api_key_env} to the API key of "
                    f"{self.endpoint} (configs/labeling/vlm.yaml: api_key_env; null for none)"
                )
        return ChatClient(
            endpoint=self.endpoint,
            model=self.model,
            api_key=key,
            timeout_s=self.timeout_s,
            max_retries=self.max_retries,
            retry_backoff_s=self.retry_backoff_s,
            temperature=self.temperature,
            max_tokens=self.max_tokens,
            allow_insecure_http=self.allow_insecure_http,
        )


@dataclass
class VLMLabeler:
    config: VLMConfig = field(default_factory=VLMConfig)
    arms: tuple[str, ...] = DEFAULT_ARMS
    name: str = "vlm"
    #: Counts of the last `label` call: asked, invalid answers, eliminated positives.
    last_counts: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._client = self.config.client()

    def sparse_frames(self, episode: EpisodeRecord) -> np.ndarray:
        return sample_frames(episode.length, episode.fps, self.config.sample_hz)

    def cameras_for(self, arm: str | None) -> tuple[str, ...]:
        return (self.config.camera_template.format(arm=arm),) if arm else ()

    def prompt(self, episode: EpisodeRecord) -> str:
        target = episode.extras.get("target")
        if not target:
            raise LabelingError(f"episode {episode.task}/{episode.seed}: extras['target'] missing")
        return self.config.user_prompt.format(target=str(target).replace("_", " "))

    def ask(self, episode: EpisodeRecord, frames: np.ndarray) -> list[int | None]:
        """The parsed answer for each frame (None where the answer was not '0' or '1')."""
        arm = acting_arm(episode, self.arms)
        camera = self.cameras_for(arm)[0]
        if camera not in episode.images:
            raise LabelingError(
                f"episode {episode.task}/{episode.seed}: no {camera!r} images; has "
                f"{sorted(episode.images)}"
            )
        user, images = self.prompt(episode), episode.images[camera]

        def one(frame: int) -> int | None:
            answer = self._client.complete(
                self.config.system_prompt, user, png_data_url(images[frame])
            )
            return parse_binary_answer(answer)

        with ThreadPoolExecutor(max_workers=max(1, self.config.concurrency)) as pool:
            return list(pool.map(one, [int(f) for f in frames]))

    def label(self, episode: EpisodeRecord) -> np.ndarray:
        frames = self.sparse_frames(episode)
        answers = self.ask(episode, frames)
        valid = np.array([a is not None for a in answers])
        if not valid.any():
            raise VLMError(
                f"episode {episode.task}/{episode.seed}: none of {len(frames)} answers from "
                f"{self.config.endpoint} was '0' or '1'"
            )
        kept = frames[valid]
        labels = np.array([a for a in answers if a is not None], dtype=np.int8)
        width = episode.state[
            :, gripper_column(acting_arm(episode, self.arms), episode.state.shape[1], self.arms)
        ]
        plausible = self.config.gripper.plausible(width)
        eliminated = 0
        if self.config.eliminate_with_gripper:
            eliminated = int((labels & ~plausible[kept]).sum())
            labels = labels & plausible[kept].astype(np.int8)
        dense = densify(kept, labels, episode.length, self.config.window)
        if self.config.refine_with_gripper:
            dense = dense & plausible.astype(np.int8)
        self.last_counts = {
            "asked": len(frames),
            "invalid": int((~valid).sum()),
            "eliminated": eliminated,
        }
        return dense.astype(np.int8)

    def fingerprint(self) -> dict[str, Any]:
        settings = asdict(self.config)
        settings.pop("api_key_env")
        settings.pop("concurrency")
        settings.pop("timeout_s")
        settings.pop("max_retries")
        settings.pop("retry_backoff_s")
        settings.pop("allow_insecure_http")  # how the answers travel, not what they are
        return {"labeler": self.name, **settings}
