"""The ``[world]`` keys of world kind ``robot``: the arena's, plus the link's.

A robot scenario is an arena scenario whose world is a robot reached over the
link (docs/robot.md): the arena's keys describe the robot's sensors, its
actions and the trial limits (``ir``, ``turn``, ``sample_period_ms``,
``max_action_ms``, ``max_trial_seconds``, ``reward``...) and are checked
against the robot's hello; the simulated LinuxBot (``ncs-des robot serve``)
builds its pymunk arena from the same table minus :data:`LINK_KEYS`.
"""

from __future__ import annotations

import re
from typing import Literal

from pydantic import Field, field_validator

from ..arena.config import ArenaConfig

#: the keys of a robot ``[world]`` that are the link's, not the arena's
LINK_KEYS = ("kind", "address", "connect_timeout_s", "silence_timeout_s", "heartbeat_s", "strict_realtime")
#: the longest of the link's timeouts, seconds (an hour)
MAX_TIMEOUT_S = 3600.0
ADDRESS = re.compile(r"tcp://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>[0-9]{1,5})")


def address_problem(address: str) -> str | None:
    """Why ``address`` is not ``tcp://HOST:PORT`` with PORT in 1..65535 (None: it is)."""
    found = ADDRESS.fullmatch(address)
    if found is None:
        return "expected tcp://HOST:PORT (e.g. tcp://127.0.0.1:5555)"
    if not 1 <= int(found["port"]) <= 65535:
        return f"expected tcp://HOST:PORT with a port in 1..65535, not {found['port']}"
    return None


class RobotConfig(ArenaConfig):
    """World kind ``robot``: a T-NCS scenario run over the robot link; the
    arena's keys (:class:`~ncs_des.worlds.arena.config.ArenaConfig`) and the link's."""

    kind: Literal["robot"]  # type: ignore[assignment]  # (narrowed to this kind's name, as every kind's Config)
    address: str = Field(
        description="where the robot listens, tcp://HOST:PORT (the learner connects; --set world.address=...)"
    )
    connect_timeout_s: float = Field(
        5.0, gt=0, le=MAX_TIMEOUT_S,
        description="wall seconds to connect and get the robot's hello before the run gives up",
    )
    silence_timeout_s: float = Field(
        2.0, gt=0, le=MAX_TIMEOUT_S,
        description="no message at all from the robot for this many wall seconds: the robot is lost",
    )
    heartbeat_s: float = Field(
        0.5, gt=0, le=MAX_TIMEOUT_S, description="the learner sends a heartbeat at least this often, wall seconds"
    )
    strict_realtime: bool = Field(
        False,
        description="an overrun (the learner more than one sample period behind the robot's clock) ends the run; "
                    "false: overruns are counted per trial",
    )  # fmt: skip

    @field_validator("address")
    @classmethod
    def _address(cls, value: str) -> str:
        problem = address_problem(value)
        if problem is not None:
            raise ValueError(problem)
        return value

    def arena_table(self) -> dict:
        """This table as the arena's (:data:`LINK_KEYS` left out, ``kind = "arena"``): what the
        simulated LinuxBot builds its arena from, and what the robot's optimum is computed in."""
        return {"kind": "arena", **self.model_dump(exclude=set(LINK_KEYS), exclude_unset=True)}
