"""EpisodeInfoReporter: print per-episode sums of ``info`` values and record an animation, on request.

Why a wrapper: rl-zoo3's ``enjoy`` prints only the episode reward and length and writes no
animation. Listed as an ``env_wrapper`` in the zoo YAML, the wrapper is saved in the run's
``config.yml``, so ``enjoy`` rebuilds it around the test env with no change to rl-zoo3. It stays a
pass-through (no output, no rendering) unless asked through environment variables, which
``python -m sb3_sdqn.enjoy`` sets: training logs stay clean and cost nothing extra.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

REPORT_ENV_VAR = "SB3_SDQN_REPORT"
"""Set to a non-empty value other than ``0`` to print the episode sums."""
ANIMATION_ENV_VAR = "SB3_SDQN_ANIMATION"
"""Set to a ``.gif`` path to record the first episode (the env needs ``render_mode="rgb_array"``)."""


class EpisodeInfoReporter(gym.Wrapper):
    """At each episode end print ``Episode <name>: <sum>`` for chosen ``info`` keys; optionally a GIF.

    :param env: the env to wrap.
    :param sum_keys: ``info`` keys summed over an episode (arrays are summed too).
    :param rename: printed name per key, e.g. ``{"delivered_mb": "throughput_mb"}``.
    :param animation_every: record one frame every this many steps (plus the reset frame).
    :param fps: frames per second of the GIF.
    :param report: print the sums; ``None`` reads ``$SB3_SDQN_REPORT``.
    :param animation_path: GIF to write after the first episode (or at ``close`` if it never ends);
        ``None`` reads ``$SB3_SDQN_ANIMATION`` (unset: no recording).
    """

    def __init__(
        self,
        env: gym.Env,
        sum_keys: Sequence[str] = (),
        rename: Mapping[str, str] | None = None,
        animation_every: int = 1,
        fps: float = 10.0,
        report: bool | None = None,
        animation_path: str | os.PathLike | None = None,
    ) -> None:
        super().__init__(env)
        if isinstance(sum_keys, str):
            sum_keys = (sum_keys,)
        unknown = sorted(set(rename or {}) - set(sum_keys))
        if unknown:
            raise ValueError(f"rename keys {unknown} are not in sum_keys={list(sum_keys)}")
        if int(animation_every) < 1:
            raise ValueError(f"animation_every={animation_every!r}: expected an integer ≥ 1")
        if not float(fps) > 0:
            raise ValueError(f"fps={fps!r}: expected a number > 0")
        self.sum_keys = tuple(sum_keys)
        self.names = {k: (rename or {}).get(k, k) for k in self.sum_keys}
        self.animation_every, self.fps = int(animation_every), float(fps)
        self.report = _flag(os.environ.get(REPORT_ENV_VAR)) if report is None else bool(report)
        if animation_path is None:
            animation_path = os.environ.get(ANIMATION_ENV_VAR) or None
        self.animation_path = None if animation_path is None else Path(animation_path)
        self.episode_sums = dict.fromkeys(self.sum_keys, 0.0)
        """The running episode's sums (read them after ``step`` returns done)."""
        self._frames: list[Any] = []
        self._steps = 0

    @property
    def recording(self) -> bool:
        """True until the animation has been written."""
        return self.animation_path is not None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        observation, info = self.env.reset(seed=seed, options=options)
        self.episode_sums = dict.fromkeys(self.sum_keys, 0.0)
        self._steps = 0
        if self.recording:
            self._record_frame()
        return observation, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        if not (self.report or self.recording):
            return observation, reward, terminated, truncated, info
        for key in self.sum_keys:
            if key in info:
                self.episode_sums[key] += float(np.sum(info[key]))
        self._steps += 1
        if self.recording and self._steps % self.animation_every == 0:
            self._record_frame()
        if terminated or truncated:
            if self.report:
                for key, name in self.names.items():
                    print(f"Episode {name}: {self.episode_sums[key]:.6g}", flush=True)
            if self.recording:
                self._write_animation()
        return observation, reward, terminated, truncated, info

    def close(self) -> None:
        if self.recording and self._frames:  # enjoy stopped mid-episode: keep what was played
            self._write_animation()
        super().close()

    def _record_frame(self) -> None:
        from PIL import Image  # only when recording

        frame = self.env.render()
        if not isinstance(frame, np.ndarray):
            raise ValueError(
                f"{ANIMATION_ENV_VAR}={self.animation_path}: env.render() returned {type(frame).__name__}; "
                "make the env with render_mode='rgb_array'"
            )
        # A palette image is ~1/3 of the RGB frame: an episode of frames stays in memory cheaply.
        self._frames.append(Image.fromarray(frame).convert("P", palette=Image.Palette.ADAPTIVE))

    def _write_animation(self) -> None:
        path, frames = self.animation_path, self._frames
        assert path is not None  # only called while recording
        path.parent.mkdir(parents=True, exist_ok=True)
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=round(1000 / self.fps), loop=0)
        print(f"Animation ({len(frames)} frames) written to {path}", flush=True)
        self.animation_path, self._frames = None, []


def _flag(value: str | None) -> bool:
    return value not in (None, "", "0")
