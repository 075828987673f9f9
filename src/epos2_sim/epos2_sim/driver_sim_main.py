"""``epos2_driver_sim``: the ``epos2_driver`` node and seven simulated EPOS2 drives in one process.

python-can's ``virtual`` bus connects buses inside one process only, so this executable runs
both ends on a virtual channel: the whole stack works without hardware. It takes the driver's
parameters (``--ros-args -p ... --params-file ...``, ``-r __ns:=/robot1``); ``can_interface``
is forced to ``sim_socketcan`` (:mod:`.sim_bus`): the driver sends through a simulated
SocketCAN interface with a transmit queue of 10 frames drained at ``bitrate``, as on a robot,
and the drives listen on the virtual channel; ``home_on_init`` is forced to true. The drives
start at the robot's home pose, not referenced (as real drives after power-up); ``~/init``
(and ``autostart:=true``) home them with the configured method (35 by default: where they
stand, no motion) at the configured ``home_position`` (by default the robot's home pose,
where they start), before ``/joint_states`` appears: a trajectory published once it appears
moves. The lifecycle transitions alone (configure, activate) do not home: the axes then stay
unreferenced until ``~/home``.

Fault injection, simulator only: the service ``~/sim/inject_emcy``
(``hybrid_interfaces/srv/InjectEmcy``) makes the simulated drive ``node_id`` raise a drive fault
with EMCY ``code`` (:meth:`.sim_drive.SimDrive.inject_emcy`: the EMCY frame, the error history
0x1003, the fault reaction into *Fault*), which the driver reports as a real drive's fault;
``~/sim/inject_stop`` (``hybrid_interfaces/srv/InjectStop``) makes it leave Operation enabled
without an EMCY (``quick_stop`` or ``disable``), as an enable input would: the driver sees it
in the status PDO alone.

SIGINT and SIGTERM stop the drives as the driver does on a real bus (halt, standstill, power
stages off, final ``~/motion_status``, lifecycle shutdown); the simulated drives are closed
after that, and the process exits 0.
"""

from __future__ import annotations

import sys
from typing import Any, List, Optional, Tuple

import rclpy
from rclpy.parameter import Parameter

from epos2_driver.driver_node import EXIT_BAD_PARAMETERS, Epos2DriverNode, build_node, init, spin
from epos2_driver.errors import ConfigError
from epos2_driver.protocol.emcy_codes import ErrorRegisterBit, describe_emcy
from epos2_driver.units import axis_scalings
from hybrid_description import ParameterError
from hybrid_interfaces.srv import InjectEmcy, InjectStop  # type: ignore[import-untyped]

from .sim_bus import SIM_INTERFACE
from .sim_group import SimulatedDrives
from .sim_main import home_positions

#: The executable's name, the prefix of its error lines.
NAME = "epos2_driver_sim"
#: The fault injection service, on the driver node (simulator only).
INJECT_EMCY_SERVICE = "~/sim/inject_emcy"
#: The stop injection service (a state change without an EMCY), on the driver node.
INJECT_STOP_SERVICE = "~/sim/inject_stop"


def inject_emcy(
    sims: SimulatedDrives, node_id: int, code: int, error_register: int = 0
) -> Tuple[bool, str]:
    """Make the simulated drive ``node_id`` raise a drive fault with EMCY ``code``.

    Args:
        sims: the simulated drives.
        node_id: the drive.
        code: the EMCY error code (not 0x0000, "no error").
        error_register: the error register bits; 0: generic.

    Returns:
        ``(success, message)``: what was raised, or why nothing was.
    """
    drive = sims.drives.get(node_id)
    if drive is None:
        return False, f"no simulated drive {node_id} (the drives are {sorted(sims.drives)})"
    if code == 0:
        return False, "EMCY code 0x0000 means no error: give a fault code, e.g. 0x2310"
    register = error_register or int(ErrorRegisterBit.GENERIC)
    drive.inject_emcy(code, register)
    return True, (
        f"drive {node_id}: EMCY 0x{code:04X} ({describe_emcy(code)}), error register "
        f"0x{register:02X} raised; the drive runs its fault reaction"
    )


def inject_stop(sims: SimulatedDrives, node_id: int, kind: str) -> Tuple[bool, str]:
    """Make the simulated drive ``node_id`` leave Operation enabled without an EMCY.

    Args:
        sims: the simulated drives.
        node_id: the drive.
        kind: ``"quick_stop"`` or ``"disable"``.

    Returns:
        ``(success, message)``: what was done, or why nothing was.
    """
    drive = sims.drives.get(node_id)
    if drive is None:
        return False, f"no simulated drive {node_id} (the drives are {sorted(sims.drives)})"
    try:
        drive.inject_stop(kind)
    except ValueError as exc:
        return False, f"drive {node_id}: {exc}"
    done = "quick stop, then switch on disabled" if kind == "quick_stop" else "disabled"
    return True, f"drive {node_id}: {done}, no EMCY sent"


def main(args: Optional[List[str]] = None) -> int:
    """Run the driver node with simulated drives until shutdown.

    Args:
        args: Command line arguments, ROS arguments included (default ``sys.argv``).

    Returns:
        The exit status: 0; 1 when a callback raised; 2 when a parameter was refused (one
        line on stderr names it).
    """
    init(args)
    node = build_node(
        NAME,
        lambda: Epos2DriverNode(
            parameter_defaults={"home_position": home_positions()},
            parameter_overrides=[
                Parameter("can_interface", Parameter.Type.STRING, SIM_INTERFACE),
                # the simulated axes are referenced as part of ~/init and autostart
                Parameter("home_on_init", Parameter.Type.BOOL, True),
            ],
            argv=args,
            # the simulated drives power up at the home pose: with no homing_method given,
            # "here" (35) is right for them (on a robot, ~/home then refuses)
            unset_homing_method=35,
        ),
    )
    if node is None:
        return EXIT_BAD_PARAMETERS
    channel = node.get_parameter("can_channel").value
    # the drives the driver will look for: its joints, node ids, scaling and limits
    try:
        description = node.description()
        node_ids = [int(v) for v in node.get_parameter("node_ids").value]
        if len(node_ids) != len(description.joint_names):
            node.build_config()  # raises the driver's own error, naming node_ids
    except (ParameterError, ConfigError) as exc:  # no drives to simulate: say why, exit 2
        text = exc.summary if isinstance(exc, ParameterError) else " ".join(str(exc).split())
        print(f"{NAME}: error: {text}", file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETERS
    try:
        node.build_config()
    except ConfigError as exc:  # e.g. a bad homing_method: configure fails and says so
        node.get_logger().error(f"the driver will refuse to configure: {exc}")
    sims = SimulatedDrives(
        "virtual",
        channel,
        node_ids,
        axis_scalings(description),
        home_positions(),
        limits=description.joint_limits,
    ).start()

    def on_inject(request: Any, response: Any) -> Any:
        response.success, response.message = inject_emcy(
            sims, int(request.node_id), int(request.code), int(request.error_register)
        )
        text = f"{INJECT_EMCY_SERVICE}: {response.message}"
        if response.success:  # (rclpy: one severity per logging call site)
            node.get_logger().warning(text)
        else:
            node.get_logger().error(text)
        return response

    node.create_service(InjectEmcy, INJECT_EMCY_SERVICE, on_inject)

    def on_inject_stop(request: Any, response: Any) -> Any:
        response.success, response.message = inject_stop(
            sims, int(request.node_id), str(request.kind)
        )
        text = f"{INJECT_STOP_SERVICE}: {response.message}"
        if response.success:
            node.get_logger().warning(text)
        else:
            node.get_logger().error(text)
        return response

    node.create_service(InjectStop, INJECT_STOP_SERVICE, on_inject_stop)
    node.get_logger().info(
        f"{len(node_ids)} simulated EPOS2 drives on virtual:{channel}, the driver on "
        f"{SIM_INTERFACE}:{channel}"
    )
    return spin(node, on_exit=sims.close)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
