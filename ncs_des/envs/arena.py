"""The robot arena (phototaxis, with or without the box) as a Gymnasium environment."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import simpy
from gymnasium import spaces
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from pydantic import ValidationError

from ..config.messages import format_validation
from ..kernel.outcomes import Cause, StepContext
from ..kernel.trial import TrialStats, perform_action
from ..worlds.arena import ArenaConfig, PhototaxisWorld


class ArenaEnv(gym.Env):
    """The arena of :mod:`ncs_des.worlds.arena` with Gymnasium's surface.

    One ``step`` is one decision.  The action runs, exactly as under the
    kernel (sensor samples every ``sample_period_ms``, bumps, the goal),
    until a bump, the goal or ``max_action_seconds`` ends it.

    * observation: the light readings L, C, R (and IR L, C, R with the box),
      ``Box(0, 5, (3,) or (6,), float64)``;
    * action: forward, left, right (``Discrete(3)``);
    * reward: the world's ``reward`` at the lit bumper, else 0;
    * ``terminated`` at the goal; ``truncated`` when the episode's time
      reaches ``max_episode_seconds`` (the kernel's trial time limit);
    * ``reset(seed=...)`` puts the robot at the start pose; a reset with no
      seed continues from where the last episode left it (after the goal's
      turnaround), as the paper's robot does; ``options={"pose": (x, y,
      heading_degrees)}`` places it;
    * ``info``: ``time`` (seconds into the episode), ``duration`` (the
      action's seconds) and ``cause`` (what ended it: ``bump``, ``goal``,
      ``timeout``, ``step_limit``);
    * ``render_mode="rgb_array"``: a top-down picture, the robot a blue disc.

    ``arena``: more ``[world]`` keys of the arena (docs/parameters.md), e.g.
    ``{"ir": True}``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    action_space: spaces.Discrete

    def __init__(self, box: bool = False, max_action_seconds: float = 5.0, max_episode_seconds: float = 300.0,
                 render_mode: str | None = None, arena: dict | None = None):  # fmt: skip
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        keys = {"box": box, "ir": box, **(arena or {}), "kind": "arena"}
        keys.update(max_action_ms=int(round(max_action_seconds * 1000)), max_trial_seconds=max_episode_seconds)
        try:
            self.cfg = ArenaConfig(**keys)
        except ValidationError as exc:
            raise ValueError(format_validation(exc, "ArenaEnv")) from None
        if self.cfg.turn != "fixed":
            raise ValueError('arena: turn = "controlled" takes a real value per action, which Discrete(3) has not')
        self.render_mode = render_mode
        self._build()
        n = self.world.n_inputs
        self.observation_space = spaces.Box(0.0, 5.0, (n,), dtype=np.float64)
        self.action_space = spaces.Discrete(self.world.n_actions)
        self._started = False

    def _build(self) -> None:
        self.world = PhototaxisWorld(self.cfg)
        self.clock = simpy.Environment()

    def _obs(self) -> np.ndarray:
        return np.clip(np.asarray(self.world.observe(), dtype=np.float64), 0.0, 5.0)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None or not self._started:
            self._build()  # the start pose: the arena itself draws no random numbers
        self.world.reset()
        pose = (options or {}).get("pose")
        if pose is not None:
            x, y, heading = (float(v) for v in pose)
            self.world.arena.set_pose(x, y, math.radians(heading))
        self._started = True
        self._trial = TrialStats(0, True, 0, None)  # the episode: no learner (an action always continues)
        return self._obs(), {"time": 0.0, "duration": 0.0, "cause": None}

    def step(self, action):
        if not self._started:
            raise RuntimeError("ArenaEnv.step: call reset() first")
        if not self.action_space.contains(action):
            raise ValueError(f"action: expected an integer in 0..{self.action_space.n - 1}, got {action!r}")
        ctx = StepContext(None)
        ctx.action = int(action)
        trial = self._trial
        out = perform_action(self.clock, self.world, ctx, trial)
        trial.performed(out, ctx)
        seconds = self.world.tick_seconds
        info = {"time": trial.elapsed * seconds, "duration": out.duration * seconds, "cause": str(out.cause)}
        truncated = out.cause is Cause.STEP_LIMIT
        return self._obs(), float(out.reward), bool(out.terminated), truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from ..plotting.arena import draw_arena  # lazy: matplotlib and pymunk drawing, only when rendering

        fig = Figure(figsize=(4.4, 3.4), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        arena = self.world.arena
        draw_arena(ax, arena, lit=arena.lit)
        x, y, heading = arena.pose
        r = self.cfg.robot_radius
        ax.add_patch(Circle((x, y), r, color="tab:blue"))
        ax.plot([x, x + r * math.cos(heading)], [y, y + r * math.sin(heading)], color="white", lw=1.5)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

