"""What every oeg_ros node shares: QoS, JSON topics, lifecycle, parameters, diagnostics, a worker, main().

Nodes stay thin: callbacks decode a message (via :mod:`oeg_ros.protocol.messages`)
and either answer at once from ROS-free state (the explainer, whose planner
work runs on its own scan thread) or hand the work to a :class:`Worker`
thread (the mock human), so no callback ever blocks an executor on a
planner call.
"""

from __future__ import annotations

import queue
import sys
import threading
import traceback
from collections import deque
from collections.abc import Callable
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import String

from oeg_ros import api
from oeg_ros.core.errors import Exit, MessageError, OegError, exit_code
from oeg_ros.protocol import messages
from oeg_ros.ros import params
from oeg_ros.ros.qos import TOPIC_QOS, profile

# Every topic's writer and reader profile, from the one table in ros/qos.py.
QOS: dict[str, QoSProfile] = {topic: profile(topic) for topic in TOPIC_QOS}
READ_QOS: dict[str, QoSProfile] = {topic: profile(topic, read=True) for topic in TOPIC_QOS}
# Dropped messages are counted by kind (see messages.counter_of); "evicted" counts
# entries a bounded structure let go of, "errors" unexpected failures.
COUNTERS = ("invalid", "oversized", "stale", "duplicate", "foreign", "out_of_turn", "evicted", "timeouts")


class Diagnostics:
    """Counters published as one DiagnosticStatus on /diagnostics, on change and once a second.

    Callbacks, workers and the executor's mission thread all count: every read
    and write of the counters goes through the lock (:meth:`count`,
    :meth:`set_count`, :meth:`get`).
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self._counts: dict[str, int] = dict.fromkeys(COUNTERS, 0)
        self.notes: dict[str, str] = {}
        self.level = DiagnosticStatus.OK
        self.message = "ok"
        self._lock = threading.Lock()
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", QOS["/diagnostics"])
        node.create_timer(1.0, self.publish)

    def count(self, key: str, n: int = 1) -> None:
        with self._lock:
            self._counts[key] = self._counts.get(key, 0) + n
        self.publish()

    def set_count(self, key: str, value: int) -> None:
        """Set a counter the caller keeps itself (e.g. the session's planner timeouts)."""
        with self._lock:
            self._counts[key] = int(value)

    def get(self, key: str) -> int:
        with self._lock:
            return self._counts.get(key, 0)

    def set(self, key: str, value: Any) -> None:
        with self._lock:
            self.notes[key] = str(value)

    def report(self, level: bytes, message: str) -> None:
        """Raise the node's status (WARN/ERROR) with a short reason, e.g. a planner timeout."""
        with self._lock:
            self.level = max(self.level, level)
            self.message = message[:500]
        self.publish()

    def publish(self) -> None:
        with self._lock:
            values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self._counts.items())]
            values += [KeyValue(key=k, value=v) for k, v in sorted(self.notes.items())]
            status = DiagnosticStatus(
                level=self.level,
                name=f"oeg_ros: {self.node.get_name()}",
                message=self.message,
                hardware_id=self.node.get_fully_qualified_name(),
                values=values,
            )
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.node.get_clock().now().to_msg()
        try:
            self._pub.publish(arr)
        except Exception:  # noqa: BLE001 - the context may be shutting down
            pass


class JsonNode(LifecycleNode):
    """A managed (lifecycle) node whose topics carry schema-checked JSON in std_msgs/String.

    As PlanSys2's nodes, the constructor only creates the node; a subclass
    reads its parameters and models in :meth:`configure` (on_configure),
    starts its work in :meth:`activate` and stops it in :meth:`deactivate`.
    :func:`main_for` drives the transitions itself unless ``autostart`` is
    false, in which case a lifecycle manager calls ``~/change_state``. A
    failed configure keeps its error, so the process exits with its code.
    """

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.kind = name  # the name its parameters are declared for (a launch file may rename the node)
        self.diag = Diagnostics(self)
        self.start_error: Exception | None = None

    def configure(self) -> None:
        """Read parameters and models, create publishers and subscriptions (raise OegError if bad)."""

    def activate(self) -> None:
        """Start serving (e.g. the executor's mission)."""

    def deactivate(self) -> None:
        """Stop what :meth:`activate` started."""

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.configure()
        except (OegError, rclpy.exceptions.ParameterException, TypeError, ValueError) as err:
            self.start_error = err
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.activate()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.deactivate()
        return super().on_deactivate(state)

    def bring_up(self) -> None:
        """Configure and activate, as a lifecycle manager would; raise the error a configure failed with."""
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise self.start_error or OegError("configuring failed")
        if self.trigger_activate() != TransitionCallbackReturn.SUCCESS:
            raise OegError("activating failed")

    def json_publisher(self, topic: str) -> Callable[[dict[str, Any]], None]:
        """Return publish(payload): validate against the topic's schema, then send."""
        schema = messages.TOPICS[topic]
        messages.prepare(schema)
        pub = self.create_publisher(String, topic, QOS[topic])

        def publish(payload: dict[str, Any]) -> None:
            pub.publish(String(data=messages.encode(schema, payload)))

        publish.publisher = pub  # type: ignore[attr-defined]
        return publish

    def json_subscription(self, topic: str, handler: Callable[[dict[str, Any]], None]) -> Any:
        """Subscribe: valid payloads go to ``handler``; bad ones are logged, counted and dropped."""
        schema = messages.TOPICS[topic]
        messages.prepare(schema)  # the first plan must not wait for jsonschema to load

        def callback(msg: String) -> None:
            try:
                payload = messages.decode(schema, msg.data)
            except MessageError as err:
                self.drop(topic, err)
                return
            self.guard(topic, handler, payload)

        return self.create_subscription(String, topic, callback, READ_QOS[topic])

    def drop(self, topic: str, err: MessageError) -> None:
        """Log and count a message that is dropped; the node keeps serving."""
        key = messages.counter_of(err)
        self.get_logger().warning(f"dropped {key} message on {topic}: {err}")
        self.diag.count(key)

    def guard(self, topic: str, fn: Callable[..., None], *args: Any) -> None:
        """Run ``fn``; a MessageError drops the message, any other error is logged, never raised."""
        try:
            fn(*args)
        except MessageError as err:
            self.drop(topic, err)
        except OegError as err:
            self.get_logger().error(f"{topic}: {err}")
            self.diag.count("errors")
        except Exception as err:  # noqa: BLE001 - keep serving; this is a bug worth a trace in the log
            self.get_logger().error(f"{topic}: unexpected {type(err).__name__}: {err}\n{traceback.format_exc()}")
            self.diag.count("errors")

    def param(self, name: str) -> Any:
        """Declare one parameter of this node from the table in ros/params.py (once) and return its value."""
        spec = params.specs_of(self.kind)[name]
        if not self.has_parameter(name):
            kinds = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
                     float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
            # A float also accepts an integer (`step_duration_s:=0`): its type is checked by spec.check.
            desc = ParameterDescriptor(
                name=name, type=kinds[spec.type], description=spec.description(), read_only=spec.read_only,
                dynamic_typing=spec.type is float,
                additional_constraints=f"one of: {', '.join(spec.choices)}" if spec.choices else "")
            self.declare_parameter(name, spec.default_value(), desc)
        return spec.check(self.get_parameter(name).value)

    def params(self) -> dict[str, Any]:
        """Declare every parameter the table gives this node and return their values by name."""
        return {name: self.param(name) for name in params.specs_of(self.kind)}


Job = tuple[str, Callable[..., None], tuple[Any, ...]]


class Worker:
    """One thread that runs jobs in arrival order, so state needs no lock and callbacks never block."""

    def __init__(self, node: JsonNode, name: str) -> None:
        self.node = node
        self.jobs: queue.Queue[Job | None] = queue.Queue()
        self.backlog: deque[Job] = deque()  # jobs a waiting job took out of turn, to run next
        self.thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.thread.start()

    def put(self, topic: str, fn: Callable[..., None], *args: Any) -> None:
        self.jobs.put((topic, fn, args))

    def get(self, timeout: float) -> Job | None:
        """Take the next job (for a job that waits for a later message); None on timeout or stop."""
        if self.backlog:
            return self.backlog.popleft()
        try:
            job = self.jobs.get(timeout=timeout)
        except queue.Empty:
            return None
        if job is None:
            self.jobs.put(None)  # keep the stop request for the main loop
        return job

    def hold(self, jobs: list[Job]) -> None:
        """Run ``jobs`` next, in their order (a waiting job put them aside)."""
        self.backlog.extendleft(reversed(jobs))

    def stop(self) -> None:
        self.jobs.put(None)
        self.thread.join(timeout=5.0)

    def _run(self) -> None:
        while True:
            job = self.backlog.popleft() if self.backlog else self.jobs.get()
            if job is None:
                return
            topic, fn, args = job
            self.node.guard(topic, fn, *args)


def run_mission(node: Any, mission: Callable[[], None], stop: threading.Event, done: threading.Event) -> None:
    """Run an executor's mission thread: a failure is logged once and makes the process exit 1.

    An error after ``stop`` was set is the context shutting down mid-publish: the mission ends quietly.
    """
    try:
        mission()
    except OegError as err:
        node.get_logger().error(f"mission aborted: {err}")
        node.exit_code = 1
    except Exception as err:  # noqa: BLE001 - see above
        if not stop.is_set():
            node.get_logger().error(f"mission aborted: {type(err).__name__}: {err}")
            node.exit_code = 1
    finally:
        done.set()


def main_for(factory: Callable[[], JsonNode], name: str, argv: list[str] | None = None) -> int:
    """Run one node until shutdown; bad parameters give one error line and a non-zero exit."""
    try:
        rclpy.init(args=sys.argv if argv is None else argv)
    except Exception as err:  # noqa: BLE001 - RCLError: malformed --ros-args
        print(f"[ERROR] [{name}]: cannot start: bad ROS arguments: {' '.join(str(err).split())[:300]}",
              file=sys.stderr)
        return Exit.USAGE
    node: JsonNode | None = None
    try:
        try:
            node = factory()
            autostart = node.param("autostart")
            if autostart:
                node.bring_up()
        except OegError as err:
            rclpy.logging.get_logger(name).error(f"cannot start: {err}")
            return exit_code(err)
        except (rclpy.exceptions.ParameterException, TypeError, ValueError) as err:
            rclpy.logging.get_logger(name).error(f"cannot start: bad parameter: {err}")
            return Exit.USAGE
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        return int(getattr(node, "exit_code", 0))
    finally:
        # A planner call still running on a worker would outlive us and leave its folder behind.
        api.stop_planners()
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
