"""A fake robot on a loopback socket, in a thread: the protocol's robot side with canned behaviour.

It listens on ``tcp://127.0.0.1:0`` (``robot.address`` is the real port), answers
the learner's hello with ``hello`` (overridable fields), runs its own clock at
``speed`` times wall time, sends a sensors message at once on ``trial_start`` and
then every ``sample_period_ms`` of its time (``readings(t)`` gives the values;
``drop(n)`` True loses the n-th), and in each trial follows ``script``: a list
of ``(after_ms, kind, reflex_ms)`` steps -- ``after_ms`` of robot time after the
trial's first motor (for the first step) or after the last ``ready``, it sends
``kind`` ("bump" or "goal") and ``reflex_ms`` later its ``ready``.  Modes for
faults: ``silent_hello`` (accepts, never answers), ``go_silent_after`` (messages
sent, then nothing), ``close_after`` (messages sent, then it closes), ``bad``
(a raw line sent after that many messages).  Every wait is a socket read with a
timeout; ``stop()`` ends the thread.
"""

from __future__ import annotations

import threading
import time

from ncs_des.link.protocol import Bump, Goal, Hello, Motor, Ready, RobotHello, Sensors, TrialStart, encode
from ncs_des.link.transport import listen


class FakeRobot:
    def __init__(self, script=(), speed: float = 10.0, sample_period_ms: int = 100, hello=None, readings=None,
                 drop=None, silent_hello=False, go_silent_after=None, close_after=None, bad=None, connections=1):
        self.script = list(script)
        self.speed = speed
        self.period = sample_period_ms
        self.hello_fields = {"robot": "fake", "inputs": ("light0", "light1", "light2"), "sample_period_ms":
                             sample_period_ms, "speed": speed, **(hello or {})}  # fmt: skip
        self.readings = readings or (lambda t: (1.0, 2.0, 3.0))
        self.drop = drop or (lambda n: False)
        self.silent_hello = silent_hello
        self.go_silent_after = go_silent_after
        self.close_after = close_after
        self.bad = bad
        self.connections = connections
        self.listener = listen("tcp://127.0.0.1:0")
        self.address = self.listener.address
        self.received: list = []  # the learner's messages, in order
        self.sent = 0
        self.trials = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def stop(self):
        self._stop.set()
        self._thread.join(5)
        self.listener.close()

    # ----------------------------------------------------------- serving
    def _serve(self):
        for _ in range(self.connections):
            conn = None
            while conn is None and not self._stop.is_set():
                conn = self.listener.accept(0.05)
            if conn is None:
                return
            try:
                self._talk(conn)
            except Exception:  # the learner went away: that connection is over
                pass
            finally:
                conn.close()

    def _now(self) -> float:
        return (time.monotonic() - self.t0) * 1000.0 * self.speed

    def _send(self, conn, msg) -> bool:
        """Send ``msg`` unless a fault mode says otherwise; False: the connection is to end."""
        if self.close_after is not None and self.sent >= self.close_after:
            return False
        if self.go_silent_after is not None and self.sent >= self.go_silent_after:
            return True
        if self.bad is not None and self.sent == self.bad[0]:
            conn.send_line(self.bad[1])
        conn.send_line(encode(msg))
        self.sent += 1
        return True

    def _talk(self, conn):
        first = None
        while first is None and not self._stop.is_set():
            first = conn.recv(0.05)
        assert isinstance(first, Hello)
        self.received.append(first)
        if self.silent_hello:
            while not self._stop.is_set() and conn.recv_line(0.05) is None:
                pass
            return
        self.t0 = time.monotonic()
        self._send(conn, RobotHello(**self.hello_fields, t=0.0))
        samples = 0
        next_sample = None  # robot ms of the next periodic sensors
        plan: list = []  # (t, message) due this trial
        steps: list = []
        seq = 0
        while not self._stop.is_set():
            now = self._now()
            due = [d for d in ([next_sample] if next_sample is not None else []) + [t for t, _ in plan[:1]]]
            wait = max(0.0, (min(due) - now) / 1000.0 / self.speed) if due else 0.05
            msg = conn.recv(min(wait, 0.05))
            now = self._now()
            if msg is not None:
                self.received.append(msg)
                if isinstance(msg, TrialStart):
                    self.trials += 1
                    steps = list(self.script)
                    plan = []
                    samples += 1
                    if not self._send(conn, Sensors(now, tuple(self.readings(now)))):
                        return
                    next_sample = now + self.period
                elif isinstance(msg, Motor) and steps and not plan:
                    after, kind, reflex = steps.pop(0)
                    seq += 1
                    plan = [(now + after, (Bump if kind == "bump" else Goal)(seq, 0.0)),
                            (now + after + reflex, Ready(seq + 1, 0.0))]  # fmt: skip
                    seq += 1
            while plan and plan[0][0] <= now:
                t, event = plan.pop(0)
                if not self._send(conn, type(event)(event.seq, t)):
                    return
            if next_sample is not None and now >= next_sample:
                samples += 1
                if not self.drop(samples) and not self._send(conn, Sensors(now, tuple(self.readings(now)))):
                    return
                next_sample += self.period
