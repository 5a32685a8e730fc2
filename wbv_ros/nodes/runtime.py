# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The node runtime: what every wbv_ros node shares, in one place.

* **Running a node**: :func:`make_executor`, :func:`spin_node` (the Jazzy ``main()``
  pattern, optionally with the executor in a thread for a node that serves an asyncio loop
  in the main thread, the dashboard), exit code 2 with one line for an invalid parameter -
  the project's validator or rclpy's descriptor check (``fs_hz:=5`` to a float parameter).
* **QoS**: :data:`IMU_QOS` (sensor data with room for bursts, :data:`IMU_QUEUE_DEPTH`).
* **Status levels**: :data:`OK`, :data:`WARN`, :data:`ERROR` (``DiagnosticStatus`` levels).
* **Parameter tables**: :func:`declare` a ``wbv_ros.core.params`` table with descriptors,
  read its :func:`values`, validate every runtime change with the table's shared validator
  (:func:`validating_callback`).
* **Input guard**: :class:`InputGuard` wraps a subscription callback so that a message that
  cannot be parsed is dropped and counted (``malformed`` on ``/diagnostics``), never raised.

Graph conventions every wbv_ros node follows: namespace, names, diagnostics.

* Every node starts in :data:`DEFAULT_NAMESPACE` (``/wbv``) unless the caller gives another
  one; ``--ros-args -r __ns:=/rig2`` (rcl's namespace remap, which overrides the namespace
  given in code) moves it, and with it every relative topic and ``~/`` service.
* Topic parameters default to relative names (``platform/imu``, ``comfort``); an absolute
  value given by a user stays absolute. ``/diagnostics``, ``/clock`` and
  ``/parameter_events`` are absolute, as ROS tools expect.
* ``/diagnostics`` statuses are named as ``diagnostic_updater`` names them
  (``<node name>: <task>``, the node name without namespace or slash) and their
  ``hardware_id`` is the sensor's ``frame_id`` when known, else the topic.
"""

from __future__ import annotations

import argparse
import copy
import signal
import struct
import sys
import threading
from typing import Any, Callable, Mapping, Sequence, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.task import Future

from wbv_ros.core.errors import ConfigError, WbvError
from wbv_ros.core.params import Param

__all__ = ['ALARMS_SUFFIX', 'declare', 'DEFAULT_NAMESPACE', 'descriptor', 'deserializing',
           'DIAGNOSTICS_TOPIC', 'ERROR', 'guarded_subscription', 'hardware_id', 'imu_frame_id',
           'IMU_QOS', 'imu_qos', 'IMU_QUEUE_DEPTH', 'InputGuard', 'make_executor', 'node_kwargs',
           'OK', 'spin_for', 'spin_node', 'STALE_S', 'status_name', 'validating_callback',
           'values', 'WARN']

# ``diagnostic_msgs/DiagnosticStatus`` levels as integers (every node's statuses); one name
# a line so that test_tooling's __all__ check sees them bound.
OK = 0
WARN = 1
ERROR = 2
IMU_QUEUE_DEPTH = 5000
"""Samples an IMU subscription queues while its callbacks are behind (per topic). A burst of
up to this many messages per stream is received whole (test/test_faults_dds.py)."""
# Sensor-data QoS (best effort, volatile) with room for bursts: drivers and bag players send
# several samples at once, and keep-last-5 would drop them. Overridable from YAML.
IMU_QOS = QoSProfile(depth=IMU_QUEUE_DEPTH, reliability=qos_profile_sensor_data.reliability,
                     durability=qos_profile_sensor_data.durability,
                     history=qos_profile_sensor_data.history)


def imu_qos() -> QoSProfile:
    """
    Return a fresh copy of :data:`IMU_QOS` for one subscription.

    rclpy applies ``qos_overrides`` to the profile it is given, in place: a shared constant
    would carry one node's override (reliable, say) into every later subscription of the
    process.
    """
    return copy.copy(IMU_QOS)


STALE_S = 3.0
"""Default ``stale_s``: a stream silent for longer than this is WARN on /diagnostics [s]."""
NodeT = TypeVar('NodeT', bound=Node)

DEFAULT_NAMESPACE = '/wbv'
"""Namespace of every wbv_ros node unless told otherwise (DESIGN.md ✦ Topics)."""
DIAGNOSTICS_TOPIC = '/diagnostics'
"""Absolute: aggregators and rqt_robot_monitor listen there whatever the namespace."""
ALARMS_SUFFIX = 'alarms'
"""The comfort node's exposure alarms go on ``<comfort output_prefix>/alarms``."""


def node_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
    """``rclpy.node.Node`` keyword arguments with the wbv namespace as the default."""
    out = dict(kwargs)
    if not out.get('namespace'):
        out['namespace'] = DEFAULT_NAMESPACE
    return out


def status_name(node: Any, task: str) -> str:
    """Name a ``/diagnostics`` status as ``diagnostic_updater`` does: ``node: task``."""
    return f'{node.get_name()}: {task}'


def hardware_id(frame_id: str | None, topic: str) -> str:
    """
    ``hardware_id`` of a status: the sensor's frame, else the topic without its leading '/'.

    Without the slash, tools that build paths from ``hardware_id`` (PlotJuggler's
    ``/diagnostics/<hardware_id>/...``) do not get an empty path element.
    """
    return frame_id if frame_id else topic.lstrip('/')


def imu_frame_id(raw: bytes) -> str:
    """``header.frame_id`` of a serialized ``sensor_msgs/Imu`` (CDR, either byte order)."""
    endian = '<' if raw[1] == 1 else '>'
    (n,) = struct.unpack_from(endian + 'I', raw, 12)
    return raw[16:16 + max(n - 1, 0)].decode('utf-8', 'replace')


# -- parameter tables ------------------------------------------------------------------------
def descriptor(p: Param) -> ParameterDescriptor:
    """
    Build the rcl descriptor (description, range) shown by ``ros2 param describe``.

    Parameters
    ----------
    p : Param
        One entry of a ``wbv_ros.core.params`` table.

    Returns
    -------
    ParameterDescriptor
    """
    d = ParameterDescriptor(description=p.description, read_only=p.read_only)
    if isinstance(p.default, list):
        # rcl cannot type an empty list ('segments: []' arrives as BYTE_ARRAY or unset):
        # accept any type here, the table's validator checks that it is a list of items.
        d.dynamic_typing = True
    if p.lo is not None and p.hi is not None and not isinstance(p.default, bool):
        if isinstance(p.default, int):
            d.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=0)]
        elif isinstance(p.default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(p.lo),
                                                         to_value=float(p.hi), step=0.0)]
    return d


def declare(node: Node, table: Sequence[Param]) -> None:
    """
    Declare every parameter of ``table`` on ``node`` with its descriptor.

    Raises
    ------
    ConfigError
        rclpy's descriptor check refused a start-up value (wrong type, out of range), with
        rclpy's reason.
    """
    try:
        node.declare_parameters('', [(p.name, p.default, descriptor(p)) for p in table])
    except ParameterException as err:
        raise ConfigError(_one_line(err)) from None


def values(node: Node, table: Sequence[Param],
           overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Return the current values by name, with ``overrides`` (a pending set) applied."""
    out = {p.name: node.get_parameter(p.name).value for p in table}
    out.update(overrides or {})
    return out


def validating_callback(node: Node, table: Sequence[Param],
                        validate: Callable[[dict[str, Any]], Any]
                        ) -> Callable[[list[Any]], SetParametersResult]:
    """
    Build an on-set-parameters callback that refuses a change the table's validator refuses.

    Parameters
    ----------
    node : Node
        The node whose parameters change.
    table : sequence of Param
        Its table.
    validate : callable
        The shared validator (the one the node ran at start-up), raising ConfigError.

    Returns
    -------
    callable
        For ``node.add_on_set_parameters_callback``; the refusal's reason names the
        parameter.
    """
    declared = {p.name for p in table}

    def on_set(changes: list[Any]) -> SetParametersResult:
        pending = {p.name: p.value for p in changes}
        if not any(p.name in pending for p in table):
            return SetParametersResult(successful=True)
        unset = [name for name, v in pending.items() if v is None and name in declared]
        if unset:
            # '[]' from the command line or a YAML file has no type: rcl would unset the
            # parameter (and every later read of it would fail): refuse it with the reason.
            return SetParametersResult(successful=False, reason=(
                f'{unset[0]}: a value without a type (an empty list [] is one) cannot be '
                'set at run time; give a typed value'))
        try:
            validate(values(node, table, pending))
        except (ConfigError, TypeError, ValueError) as err:
            # TypeError/ValueError: a value rcl let through untyped (dynamic list typing)
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)
    return on_set


# -- input guard -----------------------------------------------------------------------------
MsgT = TypeVar('MsgT')


class InputGuard:
    """
    Counts the messages a node could not parse; wraps callbacks so they never raise.

    A subscription callback wrapped by :meth:`wrap` that raises on its message (a truncated
    CDR buffer: ``struct.error``; a wrong layout: ``ValueError``, ``IndexError``...) drops
    that message, counts it per stream in :attr:`malformed` and keeps the reason for
    ``/diagnostics``; the node keeps running.
    """

    def __init__(self, logger: Any) -> None:
        self._logger = logger
        self.malformed: dict[str, int] = {}
        self.last_problem = ''

    def wrap(self, stream: str, fn: Callable[[MsgT], None]) -> Callable[[MsgT], None]:
        """``fn`` as a callback that drops (and counts) a message it cannot handle."""
        self.malformed.setdefault(stream, 0)
        counts = self.malformed

        def cb(msg: MsgT) -> None:
            try:
                fn(msg)
            except Exception as err:  # noqa: BLE001 -- any participant may send anything
                counts[stream] = counts.get(stream, 0) + 1
                self.last_problem = f'{stream}: malformed message dropped ' \
                    f'({type(err).__name__}: {err})'
                self._logger.warning(self.last_problem, throttle_duration_sec=5.0)
        return cb


def deserializing(msg_type: Any, fn: Callable[[Any], None]) -> Callable[[bytes], None]:
    """
    Wrap ``fn`` as a raw-subscription callback that deserializes, then calls it with the message.

    Why: a typed subscription deserializes inside the executor, where a malformed message
    raises out of ``spin_once`` and ends the node; on a ``raw=True`` subscription with this
    callback (wrapped by :meth:`InputGuard.wrap`) the error is the callback's, dropped and
    counted.
    """
    def cb(raw: bytes) -> None:
        fn(deserialize_message(raw, msg_type))
    return cb


def guarded_subscription(node: Node, guard: InputGuard, stream: str, msg_type: Any,
                         topic: str, fn: Callable[[Any], None], qos: QoSProfile | int,
                         **kwargs: Any) -> Any:
    """
    ``node.create_subscription`` whose malformed messages are dropped and counted.

    Parameters
    ----------
    node : Node
        The subscribing node.
    guard : InputGuard
        Counts the malformed messages under ``stream``.
    stream, msg_type, topic, fn, qos
        Counter name, message type, topic, callback (gets the deserialized message), QoS.
    **kwargs
        Passed on (``qos_overriding_options``, ``callback_group``).
    """
    return node.create_subscription(msg_type, topic,
                                    guard.wrap(stream, deserializing(msg_type, fn)), qos,
                                    raw=True, **kwargs)


# -- running a node --------------------------------------------------------------------------
def make_executor(kind: str) -> Any:
    """
    Make an executor: 'events' (``rclpy.experimental.EventsExecutor``) or 'single'.

    'events' costs ≈2–3× less per message (bench/README.md). Drive either with
    :func:`spin_for` in a loop.
    """
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:
            pass
    return SingleThreadedExecutor()


def spin_for(ex: Any, timeout_sec: float) -> None:
    """
    Run the callbacks that become ready within ``timeout_sec`` [s], then return.

    A ``SingleThreadedExecutor`` runs one callback (``spin_once``). The ``EventsExecutor``
    runs every callback of the period in its C++ loop: ``spin_until_future_complete`` of a
    future that never completes is its only entry to ``spin`` with a timeout in rclpy 7.1
    (``spin()`` takes none and returns only at shutdown), and saves ``spin_once``'s
    return to Python and re-entry per message (≈ 25 % of a bare 1 kHz subscriber's CPU,
    bench/README.md). SIGINT and shutdown stop either at once.
    """
    if isinstance(ex, Executor):
        ex.spin_once(timeout_sec=timeout_sec)
    else:
        # A fresh future each time: the executor adds a done-callback to it per call.
        ex.spin_until_future_complete(Future(), timeout_sec=timeout_sec)


def _one_line(err: BaseException) -> str:
    return ' '.join(str(err).split())


def spin_node(factory: Callable[[], NodeT], args: list[str] | None = None,
              description: str = '', executor: str | None = None,
              serve: Callable[[NodeT, threading.Thread], None] | None = None) -> int:
    """
    Run one node with the Jazzy ``main()`` pattern; return the exit code.

    An invalid parameter at start-up - refused by the project's validator (ConfigError) or
    by rclpy's descriptor check (a float given to an integer parameter, a value out of its
    range) - ends the node with a one-line reason and exit code 2. The executor runs in
    :func:`spin_for` periods of 0.1 s; SIGINT ends the loop after the current one, exit code
    0 and nothing logged.

    Parameters
    ----------
    factory : callable
        Makes the node (after ``rclpy.init``).
    args : list of str, optional
        Command line (default ``sys.argv``); ``--executor events|single`` is read here.
    description : str
        ``--help`` text.
    executor : str, optional
        Executor kind without a command-line choice (the dashboard: 'single').
    serve : callable, optional
        Runs in the main thread while the executor spins in a thread of its own, until it
        returns (the dashboard's asyncio web server); it gets the node and that thread.
    """
    argv = sys.argv if args is None else args
    parser = argparse.ArgumentParser(description=description)
    if executor is None:
        # EventsExecutor is ≈2–3× cheaper per message; either is driven by spin_for in a loop
        # (rclpy.ok() checked between periods).
        parser.add_argument('--executor', choices=('events', 'single'), default='events',
                            help="'events' (rclpy.experimental.EventsExecutor, default) or "
                                 "'single' (SingleThreadedExecutor)")
    opts = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    kind = executor or opts.executor
    rclpy.init(args=argv)
    node: NodeT | None = None
    code = 0
    stop = threading.Event()
    thread: threading.Thread | None = None
    try:
        node = factory()
        ex = make_executor(kind)
        ex.add_node(node)
        if serve is None:
            # SIGINT (Ctrl-C, ros2 launch) ends the loop at the next period: Python's default
            # handler would raise KeyboardInterrupt inside whatever callback runs, which the
            # executor logs as a FATAL exception with a traceback before it propagates.
            # (Not when SIGINT is ignored, as in a background job of a non-interactive shell.)
            main = threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is not signal.SIG_IGN
            previous = signal.signal(signal.SIGINT, lambda *_: stop.set()) if main else None
            try:
                while rclpy.ok() and not stop.is_set():
                    spin_for(ex, 0.1)
            finally:
                if main:
                    signal.signal(signal.SIGINT, previous)
        else:
            context = node.context

            def spin() -> None:
                while not stop.is_set() and rclpy.ok(context=context):
                    try:
                        spin_for(ex, 0.1)
                    except (ExternalShutdownException, KeyboardInterrupt):
                        break
            thread = threading.Thread(target=spin, name='rclpy-spin', daemon=True)
            thread.start()
            serve(node, thread)
    except (ConfigError, ParameterException) as err:
        print(f'error: invalid parameter: {_one_line(err)}', file=sys.stderr)
        code = 2
    except WbvError as err:  # e.g. a model file that cannot be read
        print(f'error: {_one_line(err)}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.set()
        if thread is not None:
            thread.join(timeout=2.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
