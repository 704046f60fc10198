"""World kind ``robot``: a T-NCS scenario run over the robot link (the learner's side).

The robot listens at ``[world] address``; the run connects to it once per
replicate, when the run asks for its clock (:meth:`RobotWorld.clock`), and
checks the robot's hello against the scenario (its inputs, actions, controls
and sample period; every mismatch is named, on one line).  Building the world
connects to nothing, so ``ncs-des validate`` of a robot scenario needs no robot.

Time is the robot's: the run's SimPy clock is a
:class:`simpy.rt.RealtimeEnvironment` (one tick a millisecond of robot time,
``factor = tick_seconds / speed``, ``speed`` from the hello; not strict).  A
reader thread parses every line the robot sends into a queue (and sends the
learner's heartbeats); the SimPy side drains the queue -- at each stretch of
an action a small process polls it every few milliseconds of robot time -- and
triggers the world's events:

* ``bump`` triggers the running stretch's event (:meth:`act`) with a
  ``Cause.BUMP`` outcome; ``ready`` then ends the reflex (:meth:`reflex`),
  whose robot time (``ready.t - bump.t``) belongs to the action;
* ``goal`` triggers it with the reward and ``terminated``; its ``ready``
  (the turnaround) belongs to no trial;
* ``sensors`` is the newest reading (:meth:`observe`: at a kernel sample, the
  reading of that instant, waited for a little); a sample whose reading does
  not come counts as a ``stale_samples`` of the trial.

An overrun -- the learner more than one sample period behind the robot's
clock when it drives the next stretch -- is counted per trial (``overruns``);
``strict_realtime`` makes the first one end the run.  A robot that cannot be
reached, closes the connection or falls silent for ``silence_timeout_s`` is
lost: :class:`~ncs_des.errors.LinkLost`, one line.  A robot world checkpoints
every trial (:attr:`RobotWorld.checkpoints_every_trial`), so a lost robot
leaves the run checkpointed at its last trial boundary and ``--resume``
continues it.  A message out of the protocol's spec ends the run with one line
naming the address and the message's number.
"""

from __future__ import annotations

import contextlib
import json
import queue
import threading
import time
import weakref
from typing import Any, ClassVar

import numpy as np
import simpy
import simpy.rt

from ...errors import LinkLost, NcsError, ScenarioError
from ...kernel.outcomes import Cause, Outcome
from ...kernel.world import TimedWorld
from ...link import protocol as wire
from ...link.transport import connect
from ..arena.config import ArenaConfig, SwapInputs
from ..arena.physics import ACTION_NAMES
from ..arena.world import optimal_time, turn_sharpness
from .config import RobotConfig

#: the SimPy side looks at the robot's messages this often while an action runs, robot milliseconds
POLL_TICKS = 5
CLIENT = "ncs-des"
LIGHT_NAMES = ("light0", "light1", "light2")
IR_NAMES = ("ir0", "ir1", "ir2")


def hello_mismatches(hello: wire.RobotHello, cfg: RobotConfig) -> list[str]:
    """What the robot's hello says that the scenario does not, one item per field:
    the field, the robot's value and the scenario's."""
    want = {
        "protocol": wire.PROTOCOL_VERSION,
        "inputs": list(LIGHT_NAMES + (IR_NAMES if cfg.ir else ())),
        "actions": list(ACTION_NAMES),
        "controls": list(wire.CONTROLS) if cfg.turn == "controlled" else [],
        "sample_period_ms": cfg.sample_period_ms,
    }
    found = []
    for key, value in want.items():
        got = getattr(hello, key)
        got = list(got) if isinstance(got, tuple) else got
        if got != value:
            found.append(f"{key}: the robot's is {json.dumps(got)}, the scenario's {json.dumps(value)}")
    return found


# ---------------------------------------------------------------- the link
class Link:
    """The learner's connection to the robot (:mod:`ncs_des.link.transport`) and a
    reader thread that puts every message received, with its number, in ``inbox``
    -- or, when the link ends, ``("closed", why)`` / ``("bad", why)`` -- and sends
    the learner's heartbeat when nothing else went out for ``heartbeat_s``.
    ``heard``: the wall time (``time.monotonic``) of the last message received."""

    def __init__(self, address: str, connect_timeout_s: float, heartbeat_s: float):
        self.address = address
        self.heartbeat_s = heartbeat_s
        try:
            self.conn = connect(address, connect_timeout_s)
        except wire.LinkError as exc:
            raise LinkLost(str(exc)) from None
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.heard = self.sent = time.monotonic()
        self._stop = threading.Event()

    def hello(self, scenario: str, timeout_s: float) -> wire.RobotHello:
        """Send the learner's hello and read the robot's, within ``timeout_s``; then start the reader."""
        self.send(wire.Hello(client=f"{CLIENT} {_version()}", scenario=scenario))
        deadline = time.monotonic() + timeout_s
        msg = None
        while msg is None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise LinkLost(f"{self.address}: the robot accepted the connection but sent no hello within "
                               f"connect_timeout_s = {timeout_s:g} s")  # fmt: skip
            try:
                msg = self.conn.recv(left)
            except wire.LinkClosed as exc:
                raise LinkLost(f"{exc} (before its hello)") from None
        if isinstance(msg, wire.Error):
            raise NcsError(f"{self.address}: the robot refused the connection: {msg.message}")
        if not isinstance(msg, wire.RobotHello):
            raise NcsError(f"{self.address}: message 1 from the robot: expected its hello, got a {msg.type!r}")
        self.heard = time.monotonic()
        threading.Thread(target=self._read, name=f"robot link {self.address}", daemon=True).start()
        return msg

    def _read(self) -> None:
        """The reader thread: messages into ``inbox`` until the link ends."""
        wait = min(0.05, self.heartbeat_s / 2)
        while not self._stop.is_set():
            try:
                msg = self.conn.recv(wait)
                if msg is not None:
                    self.heard = time.monotonic()
                    self.inbox.put((self.conn.received, msg))
                if time.monotonic() - self.sent >= self.heartbeat_s:
                    self.send(wire.Heartbeat())
            except wire.LinkClosed as exc:
                if not self._stop.is_set():
                    self.inbox.put(("closed", str(exc)))
                return
            except LinkLost as exc:
                self.inbox.put(("closed", str(exc)))
                return
            except wire.LinkError as exc:
                self.inbox.put(("bad", f"{exc} (out of the protocol's spec)"))
                return

    def send(self, msg) -> None:
        """Send one message (from either thread); a link that fails is :class:`LinkLost`."""
        try:
            self.conn.send(msg)
        except wire.LinkError as exc:
            raise LinkLost(str(exc)) from None
        self.sent = time.monotonic()

    def close(self, goodbye: bool = True) -> None:
        """Stop the robot's motors (``goodbye``) and close the link; closing twice does nothing."""
        if self._stop.is_set():
            return
        self._stop.set()
        if goodbye:
            with contextlib.suppress(LinkLost):
                self.send(wire.Stop())
        self.conn.close()


def _version() -> str:
    from ...version import __version__  # lazy: the version only when a hello is sent

    return __version__


# --------------------------------------------------------------- the world
class RobotWorld(TimedWorld[RobotConfig]):
    """World ``robot``: the phototaxis task of the arena, on a robot reached over the link.

    Public state: ``cfg``; ``link``, the :class:`Link` once the run has asked
    for its clock (None before, and in a world built by a check); ``speed``,
    the robot's clock rate from its hello; ``trial``, the trials started."""

    kind = "robot"
    Config = RobotConfig
    changes = (SwapInputs,)  # the learner's side swaps the readings; the lights and the box are the robot's
    default_cache = 0
    tick_seconds = 0.001
    #: the keeper checkpoints a run of this world after every trial: a lost robot leaves the last trial boundary
    checkpoints_every_trial: ClassVar[bool] = True

    def __init__(self, cfg: RobotConfig):
        self.cfg = cfg
        self.n_inputs = len(LIGHT_NAMES) + (len(IR_NAMES) if cfg.ir else 0)
        self.n_actions = len(ACTION_NAMES)
        self.controls = 1 if cfg.turn == "controlled" else 0
        self.sample_ticks = cfg.sample_period_ms
        self.max_action_ticks = cfg.max_action_ms
        self.max_trial_ticks = int(round(cfg.max_trial_seconds * 1000))
        self.link: Link | None = None
        self.speed = 1.0
        self.trial = 0
        self._order = list(range(self.n_inputs))  # the learner's input k is the robot's reading _order[k]
        self._env: Any = None
        self._origin = 0.0  # the env tick of robot time 0
        self._reading: np.ndarray | None = None
        self._reading_t = 0.0  # its robot time
        self._fresh = False  # a reading came since the last sample
        self._seq = 0  # the last event message's seq
        self._motor: tuple | None = None  # the last motor command sent, until a contact (then None)
        self._contact: Any = None  # (event, start tick) of the running stretch
        self._stretch = 0  # the stretch's number: the poller of an older one stops
        self._reflex: Any = None  # [event or None, contact message, tick] while a reflex runs
        self._ready: wire.Ready | None = None  # the "ready" of a reflex not yet asked for
        self._struck: wire.Bump | wire.Goal | None = None  # a bump or goal that came with no stretch running
        self._overruns = 0
        self._stale = 0
        self._observed: Any = None  # the tick of the last observe()
        self._reflexed = False  # a reflex ended since it

    @classmethod
    def from_config(cls, cfg: RobotConfig, base_dir=None, rng=None) -> RobotWorld:
        """The world of ``cfg``; it connects to nothing until the run asks for its :meth:`clock`."""
        return cls(cfg)

    # ------------------------------------------------------------ its state
    def save_state(self) -> dict:
        """``trial``: the trials started; ``order``: the readings' order after the
        ``swap_inputs`` changes applied.  The link is no state, and the robot's pose is the robot's."""
        return {"trial": self.trial, "order": list(self._order)}

    def load_state(self, state: dict) -> None:
        trial, order = state["trial"], state["order"]
        if isinstance(trial, bool) or not isinstance(trial, int) or trial < 0:
            raise ValueError(f"trial: expected a whole number >= 0, got {trial!r}")
        if not isinstance(order, list) or sorted(order) != list(range(self.n_inputs)):
            raise ValueError(f"order: expected a permutation of 0..{self.n_inputs - 1}, got {order!r}")
        self.trial = trial
        self._order = [int(k) for k in order]

    # ------------------------------------------------------------ the clock
    def clock(self, initial_time: int = 0) -> simpy.Environment:
        """Connect to the robot (its hello checked against the scenario) and return the
        run's realtime clock at ``initial_time``, running at the robot's speed."""
        self._connect()
        env = simpy.rt.RealtimeEnvironment(initial_time=initial_time, factor=self.tick_seconds / self.speed,
                                           strict=False)  # fmt: skip
        self._env = env
        return env

    def _connect(self) -> None:
        if self.link is not None:
            return
        cfg = self.cfg
        link = Link(cfg.address, cfg.connect_timeout_s, cfg.heartbeat_s)
        try:
            hello = link.hello("", cfg.connect_timeout_s)
            wrong = hello_mismatches(hello, cfg)
            if wrong:
                raise ScenarioError(f"{cfg.address}: the robot {hello.robot!r} does not fit the scenario's "
                                    f"[world]: {'; '.join(wrong)}")  # fmt: skip
        except BaseException:
            link.close(goodbye=False)
            raise
        self.link = link
        self.speed = hello.speed
        self._seq = 0
        weakref.finalize(self, link.close)

    def close(self) -> None:
        """Stop the robot and close the link (the run's end; a later run connects again)."""
        if self.link is not None:
            self.link.close()
            self.link = None

    # ----------------------------------------------------------- messages
    def _silent(self) -> float:
        assert self.link is not None
        return time.monotonic() - self.link.heard

    def _lost(self, why: str) -> LinkLost:
        trial = self.trial - 1
        kept = f"after trial {trial - 1}" if trial >= 1 else "of no trial yet"
        return LinkLost(f"{self.cfg.address}: {why}, in trial {max(trial, 0)}; the run keeps its checkpoint "
                        f"{kept} (--resume continues it once the robot is back)")  # fmt: skip

    def _handle(self, number, msg) -> None:
        """One message (or the link's end) from the reader thread, on the SimPy side."""
        if number == "bad":
            raise NcsError(msg)
        if number == "closed":
            assert self.link is not None
            self.link.close(goodbye=False)
            raise self._lost(msg)
        if isinstance(msg, wire.Sensors):
            if len(msg.values) != self.n_inputs:
                raise NcsError(f"{self.cfg.address}: message {number} (sensors) is out of the protocol's spec: "
                               f"field 'values': expected the hello's {self.n_inputs} readings, got "
                               f"{len(msg.values)}")  # fmt: skip
            self._reading = np.array(msg.values, dtype=np.float64)[self._order]
            self._reading_t = msg.t
            self._fresh = True
        elif isinstance(msg, wire.Bump | wire.Goal | wire.Ready):
            if msg.seq != self._seq + 1:
                raise NcsError(f"{self.cfg.address}: message {number} ({msg.type}) has seq {msg.seq}, expected "
                               f"{self._seq + 1}: an event message was lost")  # fmt: skip
            self._seq = msg.seq
            if isinstance(msg, wire.Ready):
                self._on_ready(number, msg)
            else:
                self._on_contact(msg)
        elif isinstance(msg, wire.Error):
            raise self._lost(f"the robot reported an error ({msg.message})")
        elif isinstance(msg, wire.RobotHello):
            raise NcsError(f"{self.cfg.address}: message {number} is a second hello (out of the protocol's spec)")

    def _on_contact(self, msg: wire.Bump | wire.Goal) -> None:
        env = self._env
        if self._contact is None or self._contact[0].triggered:
            self._struck = msg  # between stretches: the next stretch takes it at once
            self._reflex = [None, msg, env.now]
            return
        event, start = self._contact
        at = int(round(self._origin + msg.t))  # the robot's time of the contact on the run's clock
        duration = min(max(at - start, 0), int(env.now - start))
        if isinstance(msg, wire.Bump):
            event.succeed(Outcome(0.0, False, duration, Cause.BUMP))
        else:
            event.succeed(Outcome(self.cfg.reward, True, duration, Cause.GOAL))
        self._contact = None
        self._reflex = [None, msg, env.now]
        self._motor = None  # the robot ignores motors until ready, then waits for one

    def _on_ready(self, number: int, msg: wire.Ready) -> None:
        if self._reflex is None:
            raise NcsError(f"{self.cfg.address}: message {number} (ready, seq {msg.seq}) follows no bump or goal "
                           "(out of the protocol's spec)")  # fmt: skip
        event, contact, at = self._reflex
        if event is None:
            self._ready = msg
            return
        self._finish_reflex(event, contact, at, msg)

    def _finish_reflex(self, event, contact, at, ready: wire.Ready) -> None:
        """The reflex is over: its ticks (the bump's, robot time from bump to ready; the goal's 0),
        once the run's clock has run them."""
        self._reflex = self._ready = None
        self._reflexed = True
        if isinstance(contact, wire.Goal):
            event.succeed(0)
            return
        ticks = max(int(round(ready.t - contact.t)), 0)
        wait = ticks - int(self._env.now - at)
        if wait <= 0:
            event.succeed(ticks)
        else:
            self._env.process(self._later(event, wait, ticks))

    @staticmethod
    def _later(event, wait: int, value):
        yield event.env.timeout(wait)
        event.succeed(value)

    def _drain(self) -> None:
        """Handle the messages come so far; a robot silent too long is lost."""
        assert self.link is not None
        inbox = self.link.inbox
        while True:
            try:
                number, msg = inbox.get_nowait()
            except queue.Empty:
                break
            self._handle(number, msg)
        if self._silent() > self.cfg.silence_timeout_s:
            raise self._lost(f"the robot fell silent (no message for silence_timeout_s = "
                             f"{self.cfg.silence_timeout_s:g} s)")

    def _wait(self, done, timeout_s: float | None = None) -> None:
        """Block (outside SimPy's time) handling messages until ``done()`` or ``timeout_s``
        of wall time (None: no limit), the robot being silent at most ``silence_timeout_s``."""
        assert self.link is not None
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not done():
            left = self.cfg.silence_timeout_s - self._silent()
            if deadline is not None:
                if time.monotonic() >= deadline:
                    return
                left = min(left, deadline - time.monotonic())
            try:
                number, msg = self.link.inbox.get(timeout=max(left, 0.001))
            except queue.Empty:
                self._drain()  # raises once the silence is long enough
                continue
            self._handle(number, msg)

    def _poll(self, env, stretch: int, ticks: int | None):
        """A SimPy process: drain the robot's messages every :data:`POLL_TICKS` while
        stretch ``stretch`` runs, ``ticks`` long (not at its last tick: the next stretch
        drains first), or (``ticks`` None) until the reflex is over."""
        step = max(1, min(POLL_TICKS, self.sample_ticks))
        end = None if ticks is None else env.now + ticks
        while end is None or env.now + step < end:
            yield env.timeout(step)
            if self._stretch != stretch:
                return
            self._drain()
            if ticks is None and self._reflex is None:
                return

    # --------------------------------------------------------- the surface
    def reset(self) -> np.ndarray:
        """Send ``trial_start`` and return the robot's answer, its first reading.  A
        bump or goal after the last trial's end is waited out (its reflex)."""
        if self.link is None:
            self._connect()  # (a driver that did not ask for the clock: the link all the same)
        assert self.link is not None
        self._drain()
        self._struck = None  # a bump or goal after the trial's end belongs to no trial
        if self._reflex is not None and self._reflex[0] is None:
            self._wait(lambda: self._ready is not None)
        self._reflex = self._ready = None
        self.link.send(wire.TrialStart(self.trial))
        self.trial += 1
        self._motor = self._contact = None
        self._overruns = self._stale = 0
        self._fresh = False
        self._wait(lambda: self._fresh)
        self._fresh = False
        env = self._env
        if env is not None:
            if isinstance(env, simpy.rt.RealtimeEnvironment):
                env.env_start = env.now  # the trial starts now: a lag behind the wall clock is forgiven
                env.sync()  # (SimPy's sync() moves only the wall side of the mapping)
            self._origin = env.now - self._reading_t
        assert self._reading is not None
        return self._reading.copy()

    def observe(self) -> np.ndarray:
        """The newest reading (a fresh array).  At a sample the reading of that instant is
        waited for (wall time, at most half a sample period of robot time): the robot's
        sensor grid and the kernel's sample timer fall on the same instants, and the
        reading comes after them by the link's latency.  A sample whose reading did not
        come within that wait (lost, or late) counts as stale, and the learner gets the
        newest it has -- not the input of the decision after a sample, at the same tick,
        nor the one after a reflex."""
        self._contact = None  # no stretch runs now: a bump from here on ends the next one at once
        env = self._env
        now = None if env is None else env.now
        if now is not None and now != self._observed and not self._reflexed and self.link is not None:
            half = self.sample_ticks / 2
            late = self._origin + self._reading_t < now - half  # the reading of this instant has not come yet
            if late:  # wait for it until half a period after the instant (wall time; none if that is past)
                if isinstance(env, simpy.rt.RealtimeEnvironment):
                    until = env.real_start + (now + half - env.env_start) * env.factor - time.monotonic()
                else:
                    until = half * self.tick_seconds / self.speed
                self._drain()
                self._wait(lambda: self._origin + self._reading_t >= now - half, max(until, 0.0))
                if self._origin + self._reading_t < now - half:
                    self._stale += 1
        self._fresh = self._reflexed = False
        self._observed = now
        assert self._reading is not None
        return self._reading.copy()

    def act(self, env, action: int, ticks: int, controls=None):
        """Send a motor command if the action (or its sharpness) changed, and return the
        stretch's event: it fires at the robot's bump or goal, if one comes in the ``ticks``."""
        if self._env is None:
            self._env = env
            self._origin = env.now - self._reading_t
        self._check_realtime(env)
        sharpness = min(max(float(turn_sharpness(controls)), 0.0), 1.0) if self.controls else None
        motor = (int(action), sharpness)
        assert self.link is not None
        if motor != self._motor:
            self.link.send(wire.Motor.of(int(action), sharpness))
            self._motor = motor
        self._stretch += 1
        event = env.event()
        self._contact = (event, env.now)
        if self._struck is not None:  # a bump or goal that came between two stretches ends this one at once
            struck, self._struck = self._struck, None
            self._on_contact(struck)
        else:
            self._drain()
        if not event.triggered:
            env.process(self._poll(env, self._stretch, ticks))
        return event

    def reflex(self, env, outcome) -> simpy.Event:
        """The event of the robot's reflex after ``outcome``'s bump or goal: it fires at the
        robot's ``ready``, valued the reflex's robot ticks (the bump's reversal; 0 for the goal)."""
        event = env.event()
        if self._reflex is None:  # (no contact pending: nothing to wait for)
            return event.succeed(0)
        self._reflex[0] = event
        if self._ready is not None:
            self._finish_reflex(event, self._reflex[1], self._reflex[2], self._ready)
            return event
        self._stretch += 1
        env.process(self._poll(env, self._stretch, None))
        return event

    def _check_realtime(self, env) -> None:
        """Count an overrun if the learner is more than one sample period behind the wall clock."""
        if not isinstance(env, simpy.rt.RealtimeEnvironment):
            return
        behind = env.env_start + (time.monotonic() - env.real_start) / env.factor - env.now
        if behind > self.sample_ticks:
            self._overruns += 1
            if self.cfg.strict_realtime:
                raise NcsError(f"{self.cfg.address}: world.strict_realtime: the learner fell {behind:.0f} ms of robot "
                               f"time behind the robot (more than sample_period_ms = {self.sample_ticks}) in trial "
                               f"{self.trial - 1}")  # fmt: skip

    def trial_extras(self) -> dict:
        """``overruns``: the stretches the learner drove more than a sample period late;
        ``stale_samples``: the samples whose reading did not come (:meth:`observe`)."""
        return {"overruns": self._overruns, "stale_samples": self._stale}

    def apply_change(self, change) -> None:
        """``swap_inputs``: the learner sees two readings swapped."""
        if not isinstance(change, SwapInputs):
            raise ScenarioError(f"kind: a robot world takes only swap_inputs changes, not {change.kind!r}")
        i, j = change.inputs
        for k in (i, j):
            if not 0 <= k < self.n_inputs:
                raise ScenarioError(f"inputs: input {k} does not exist (this robot has {self.n_inputs} inputs)")
        self._order[i], self._order[j] = self._order[j], self._order[i]

    def optimum(self) -> dict[str, float]:
        """``optimal_time``: the scripted controller's mean time to goal in the arena this
        scenario describes (the simulated LinuxBot's; a real robot's may differ)."""
        return {"optimal_time": optimal_time(ArenaConfig(**self.cfg.arena_table()))}
