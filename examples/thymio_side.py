"""The robot link's robot side for a Thymio II, through its device manager -- UNTESTED ON HARDWARE.

*** UNTESTED ON HARDWARE: written against tdmclient's documented API (ClientAsync, node.lock,
node.wait_for_variables, cached variables node.v..., node.flush), never run with a Thymio. Only
``--help`` is tested. Treat it as a starting point, and check every constant below on your robot. ***

It is ``examples/robot_side.py`` (the protocol, the sensor grid, the reflexes, the heartbeats) with
``Robot`` replaced by ``ThymioRobot``, whose five functions talk to a Thymio II through the Thymio
Device Manager of Thymio Suite (``pip install tdmclient``; the TDM is found by zeroconf, or given by
``--tdm-addr``/``--tdm-port``). It runs on the computer the Thymio is plugged into (USB or the RF
dongle), and the learner connects to it as to any robot:

    python3 examples/thymio_side.py --address tcp://0.0.0.0:5555
    ncs-des run scenarios/phototaxis-robot.toml --set world.address=tcp://THIS_COMPUTER:5555 -o thymio.h5

The Thymio is not the LinuxBot, and the mapping is a choice:

* **light readings**: a Thymio has no light sensors. The readings are its front horizontal proximity
  sensors, left (``prox.horizontal[0]``), centre (``[2]``) and right (``[4]``), scaled from 0..4500
  to 0..5. These see infrared, so the "light" should be an IR beacon (an IR LED lamp), or a light
  sensor add-on read here instead;
* **IR readings** (``--ir``): the same three sensors (the Thymio's obstacle sensors are the same
  diodes);
* **bumper**: a Thymio has no bump switch. A front proximity reading above ``--bump-threshold``
  (close contact) counts as a bump;
* **goal**: the centre button (``button.center``), pressed by the person or the base station that
  watches the lit bumper -- the paper's computer watching the light bumpers. Replace it with your
  own signal;
* **wheels**: ``motor.left.target``/``motor.right.target`` in Thymio units, about
  ``MM_S_PER_UNIT`` mm/s each (a commonly quoted figure; measure yours); the wheel base is about
  9.5 cm.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import robot_side  # noqa: E402  (the protocol's side, beside this file)

#: Thymio motor units to speed: about 0.43 mm/s per unit (500 units ~ 0.2 m/s); measure yours
MM_S_PER_UNIT = 0.43
#: the largest motor target
MAX_UNITS = 500
#: the horizontal proximity sensors' largest reading (touching)
PROX_MAX = 4500.0
#: indices of the front-left, front-centre and front-right horizontal proximity sensors
FRONT = (0, 2, 4)


class ThymioRobot(robot_side.Robot):
    """A Thymio II through tdmclient (UNTESTED ON HARDWARE)."""

    SPEED = 0.122  # the LinuxBot's wheel speed, m/s: 284 Thymio units
    WHEEL_BASE = 0.095
    REVERSE_M = 0.10

    def __init__(self, tdm_addr=None, tdm_port=None, bump_threshold=4000.0):
        try:
            from tdmclient import ClientAsync  # lazy: only the Thymio needs it; --help works without
        except ImportError:
            raise SystemExit("thymio_side.py: error: tdmclient is not installed (pip install tdmclient)") from None
        self.bump_threshold = bump_threshold
        self.client = ClientAsync(tdm_addr=tdm_addr, tdm_port=tdm_port)
        self.node = self.client.aw(self.client.wait_for_node())
        self.client.aw(self.node.lock())
        self.client.aw(self.node.wait_for_variables({"prox.horizontal", "button.center"}))

    def _fresh(self) -> None:
        self.client.process_waiting_messages()  # the TDM's latest variable values into node.v

    def _front(self) -> list:
        self._fresh()
        prox = self.node.v.prox.horizontal
        return [float(prox[k]) for k in FRONT]

    def read_light_sensors(self) -> list:
        return [5.0 * min(v / PROX_MAX, 1.0) for v in self._front()]

    def read_ir(self) -> list:
        return [5.0 * min(v / PROX_MAX, 1.0) for v in self._front()]

    def set_motors(self, left: float, right: float) -> None:
        def units(v):
            return int(max(-MAX_UNITS, min(MAX_UNITS, round(v * 1000.0 / MM_S_PER_UNIT))))

        self.node.v.motor.left.target = units(left)
        self.node.v.motor.right.target = units(right)
        self.node.flush()

    def bumper_pressed(self) -> bool:
        return max(self._front()) >= self.bump_threshold

    def goal_reached(self) -> bool:
        self._fresh()
        return bool(self.node.v.button.center)


def main(argv=None) -> int:
    p = robot_side.build_parser()
    p.description = ("The robot's side of the ncs-des robot link for a Thymio II via tdmclient "
                     "(UNTESTED ON HARDWARE; docs/robot.md).")  # fmt: skip
    p.set_defaults(name="thymio-ii")
    p.add_argument("--tdm-addr", help="the Thymio Device Manager's host (default: found by zeroconf)")
    p.add_argument("--tdm-port", type=int, help="the Thymio Device Manager's TCP port (default: found by zeroconf)")
    p.add_argument("--bump-threshold", type=float, default=4000.0,
                   help="a front proximity reading at or above this is a bump (0..4500, default 4000)")
    args = p.parse_args(argv)
    robot = ThymioRobot(args.tdm_addr, args.tdm_port, args.bump_threshold)
    try:
        return robot_side.serve(args, robot)
    finally:
        robot.set_motors(0.0, 0.0)
        robot.client.aw(robot.node.unlock())


if __name__ == "__main__":
    sys.exit(main())
