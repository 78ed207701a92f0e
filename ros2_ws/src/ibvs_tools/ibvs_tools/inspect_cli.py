"""``ibvs_inspect``: look at a running pipeline from another terminal (there is no ``ros2`` CLI here).

Subcommands: ``nodes``; ``topics`` (types and publisher/subscriber counts); ``echo TOPIC`` (readable
fields; images and clouds summarised, feature and prediction clouds as a table); ``hz TOPIC`` and
``bw TOPIC`` (rate and bandwidth over a window); ``params NODE`` (names, values, descriptions);
``set NODE NAME VALUE`` (the value parsed as YAML: 0.5, true, [1, 2], text); ``call SERVICE [true|false]``
(std_srvs Trigger and SetBool services: ``/ibvs/teach_setpoint``, ``/ibvs/enable true``, ``/scara/estop``). The domain is
``--domain-id`` or ``ROS_DOMAIN_ID`` (the launcher prints it); discovery stays on localhost. On a real ROS 2
install ``ros2 topic echo/hz/bw`` and ``ros2 param`` work on the same topics: all messages are standard.
"""
from __future__ import annotations

import argparse
import faulthandler
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import yaml

from ibvs_core.errors import IbvsInputError

ARRAY_PREVIEW = 8
SUMMARISED_TYPES = {"sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/PointCloud2"}
# Discovery here takes 0.05-2.6 s, but a participant that missed the first exchange is heard at its next
# announcement, which Fast DDS sends every 3 s: a calm of the graph must outlast that, and a wait for one
# topic or service must allow several (5 s once missed a service on a loaded machine).
GRAPH_SETTLE_S = 4.0
GRAPH_TIMEOUT_S = 12.0
# Leaving the graph once hung after a command had printed its result (in the DDS teardown; not reproduced):
# past this many seconds the process prints every thread's stack to stderr and exits with 1 (its output
# flushed before).
TEARDOWN_TIMEOUT_S = 10.0


class InspectError(IbvsInputError):
    """What the user asked for is not in the graph (topic, service) or did not answer."""


def to_readable(msg: Any) -> Any:
    """A message as nested dicts, lists and plain Python scalars (YAML-safe), long arrays shortened; a
    ``byte`` field (e.g. DiagnosticStatus ``level``) is its number."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: (getattr(msg, name)[0] if kind in ("byte", "octet") and len(getattr(msg, name)) == 1
                       else to_readable(getattr(msg, name)))
                for name, kind in msg.get_fields_and_field_types().items()}
    if isinstance(msg, (bytes, bytearray)) or (isinstance(msg, np.ndarray) and msg.dtype == np.uint8):
        return f"<{len(msg)} bytes>"
    if isinstance(msg, (list, tuple, np.ndarray)) or type(msg).__name__ == "array":
        items = list(msg)
        shown = [to_readable(v) for v in items[:ARRAY_PREVIEW]]
        return shown if len(items) <= ARRAY_PREVIEW else shown + [f"... ({len(items)} items)"]
    if isinstance(msg, (bool, np.bool_)):
        return bool(msg)
    if isinstance(msg, (int, np.integer)):
        return int(msg)
    if isinstance(msg, (float, np.floating)):
        return round(float(msg), 6)
    return msg


def summarise(type_name: str, msg: Any) -> str:
    """One readable block for an image or a cloud (the feature clouds decoded)."""
    stamp = f"{msg.header.stamp.sec}.{msg.header.stamp.nanosec:09d}"
    if type_name.endswith("PointCloud2"):
        from ibvs_common.feature_cloud import FeatureCloudError, from_cloud, from_prediction_cloud

        names = [f.name for f in msg.fields]
        head = f"stamp {stamp}  frame {msg.header.frame_id}  {msg.width}x{msg.height} points, fields {names}"
        for decode in (from_cloud, from_prediction_cloud):
            try:
                decoded = decode(msg)
            except FeatureCloudError:
                continue
            features = getattr(decoded, "features", decoded)
            rows = [head, "  id valid     u_l     v_l     u_r     v_r       x       y       z" +
                    ("   du_l   dv_l  sigma_mm" if decoded is not features else "")]
            for k in range(len(features.ids)):
                row = (f"  {features.ids[k]:2d} {int(features.valid[k]):5d} " +
                       " ".join(f"{v:7.2f}" for v in (*features.left[k], *features.right[k])) + " " +
                       " ".join(f"{v:7.4f}" for v in features.points[k]))
                if decoded is not features:
                    row += f" {decoded.velocity_left[k, 0]:6.1f} {decoded.velocity_left[k, 1]:6.1f} " \
                           f"{1e3 * decoded.sigma[k]:8.3f}"
                rows.append(row)
            return "\n".join(rows)
        return head
    size = f"{msg.width}x{msg.height} {msg.encoding}" if hasattr(msg, "encoding") else msg.format
    return f"stamp {stamp}  frame {msg.header.frame_id}  {size}  {len(msg.data)} bytes"


class Inspector:
    """A short-lived rclpy node that looks at the graph."""

    def __init__(self) -> None:
        import rclpy

        from ibvs_common.node_runner import participant_creation_lock

        rclpy.init()
        with participant_creation_lock():
            self.node = rclpy.create_node(f"ibvs_inspect_{os.getpid()}")
        self._rclpy = rclpy

    def close(self) -> None:
        """Leave the graph."""
        self.node.destroy_node()
        self._rclpy.try_shutdown()

    def spin_for(self, seconds: float, until=lambda: False) -> None:
        """Spin until ``seconds`` pass or ``until()`` holds."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not until():
            self._rclpy.spin_once(self.node, timeout_sec=0.05)

    def discover(self, settle: float = GRAPH_SETTLE_S, timeout: float = GRAPH_TIMEOUT_S) -> None:
        """Spin until the graph (nodes and topics) has not changed for ``settle`` s, at most ``timeout`` s
        (with 2 s, then 3 s of calm, a loaded machine once listed nodes short)."""
        deadline = time.monotonic() + timeout
        seen, stable_since = None, time.monotonic()
        while time.monotonic() < deadline:
            now = (sorted(self.node.get_node_names_and_namespaces()), sorted(self.node.get_topic_names_and_types()))
            if now != seen:
                seen, stable_since = now, time.monotonic()
            elif time.monotonic() - stable_since >= settle and len(now[0]) > 1:
                return
            self.spin_for(0.1)

    def topic_type(self, topic: str, wait: float) -> str:
        """The type of ``topic`` (waits up to ``wait`` s for it to appear)."""
        deadline = time.monotonic() + wait
        while True:
            types = dict(self.node.get_topic_names_and_types())
            if topic in types:
                return types[topic][0]
            if time.monotonic() > deadline:
                raise InspectError(f"no topic {topic} in domain {os.environ.get('ROS_DOMAIN_ID')}")
            self.spin_for(0.2)

    def subscribe(self, topic: str, callback, raw: bool = False, wait: float = GRAPH_TIMEOUT_S) -> str:
        """Subscribe with a QoS every publisher matches (best effort, volatile); returns the type name."""
        from rclpy.qos import qos_profile_sensor_data

        from ibvs_common.msg_definitions import message_class

        type_name = self.topic_type(topic, wait)
        self.node.create_subscription(message_class(type_name), topic, callback, qos_profile_sensor_data, raw=raw)
        return type_name

    def call(self, service_type, name: str, request, wait: float = 10.0):
        """Call a service and return its response (:class:`InspectError` when it does not answer)."""
        from ibvs_common.graph import call_service

        client = self.node.create_client(service_type, name)
        if not client.wait_for_service(timeout_sec=wait):
            raise InspectError(f"service {name} not available")
        response = call_service(self.node, client, request, wait)
        if response is None:
            raise InspectError(f"{name} did not answer")
        return response


def parameter_value(value: Any):
    """A Python value as an rcl_interfaces ParameterValue."""
    from rcl_interfaces.msg import ParameterType, ParameterValue

    if isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    if isinstance(value, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    if isinstance(value, list) and value and all(isinstance(v, bool) for v in value):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL_ARRAY, bool_array_value=value)
    if isinstance(value, list) and value and all(isinstance(v, int) for v in value):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY, integer_array_value=value)
    if isinstance(value, list) and all(isinstance(v, (int, float)) for v in value):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=[float(v) for v in value])
    if isinstance(value, list):
        return ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY, string_array_value=[str(v) for v in value])
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(value))


def from_parameter_value(value) -> Any:
    """An rcl_interfaces ParameterValue as a Python value."""
    fields = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value", 5: "byte_array_value",
              6: "bool_array_value", 7: "integer_array_value", 8: "double_array_value", 9: "string_array_value"}
    return to_readable(getattr(value, fields[value.type])) if value.type in fields else None


def command_echo(inspector: Inspector, args: argparse.Namespace) -> int:
    received = []
    deadline = time.monotonic() + args.timeout
    type_name = inspector.subscribe(args.topic, received.append, wait=args.timeout)
    printed = 0
    while printed < args.count and time.monotonic() < deadline:
        inspector.spin_for(0.2, lambda: bool(received))
        while received and printed < args.count:
            msg = received.pop(0)
            text = summarise(type_name, msg) if type_name in SUMMARISED_TYPES else \
                yaml.safe_dump(to_readable(msg), sort_keys=False, width=120).rstrip()
            print(text + "\n---", flush=True)
            printed += 1
    return 0 if printed else 1


def command_rate(inspector: Inspector, args: argparse.Namespace) -> int:
    samples: list[tuple[float, int]] = []
    inspector.subscribe(args.topic, lambda data: samples.append((time.monotonic(), len(data))), raw=True)
    inspector.spin_for(args.window)
    if len(samples) < 2:
        print(f"{args.topic}: {len(samples)} message(s) in {args.window:.1f} s")
        return 1
    times = np.array([t for t, _ in samples])
    sizes = np.array([n for _, n in samples])
    span = times[-1] - times[0]
    gaps = np.diff(times)
    if args.command == "hz":
        print(f"{args.topic}: average rate {(len(times) - 1) / span:.2f} Hz over {len(times)} messages; "
              f"period min {gaps.min() * 1e3:.1f} ms, max {gaps.max() * 1e3:.1f} ms, std {gaps.std() * 1e3:.1f} ms")
    else:
        print(f"{args.topic}: {sizes[1:].sum() / span / 1e6:.3f} MB/s over {len(times)} messages; "
              f"mean size {sizes.mean() / 1e3:.1f} kB, max {sizes.max() / 1e3:.1f} kB")
    return 0


def command_params(inspector: Inspector, args: argparse.Namespace) -> int:
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters

    node = "/" + args.node.lstrip("/")
    names = sorted(inspector.call(ListParameters, f"{node}/list_parameters", ListParameters.Request()).result.names)
    values = inspector.call(GetParameters, f"{node}/get_parameters", GetParameters.Request(names=names)).values
    descriptors = inspector.call(DescribeParameters, f"{node}/describe_parameters",
                                 DescribeParameters.Request(names=names)).descriptors
    for name, value, descriptor in zip(names, values, descriptors):
        note = descriptor.description + (" [read-only]" if descriptor.read_only else "")
        print(f"{name}: {from_parameter_value(value)!r}" + (f"    # {note}" if note else ""))
    return 0


def command_set(inspector: Inspector, args: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters

    node = "/" + args.node.lstrip("/")
    value = yaml.safe_load(args.value)
    request = SetParameters.Request(parameters=[Parameter(name=args.name, value=parameter_value(value))])
    result = inspector.call(SetParameters, f"{node}/set_parameters", request).results[0]
    print(f"{node} {args.name} := {value!r}: " + ("ok" if result.successful else f"refused ({result.reason})"))
    return 0 if result.successful else 1


def command_call(inspector: Inspector, args: argparse.Namespace) -> int:
    from std_srvs.srv import SetBool, Trigger

    deadline = time.monotonic() + GRAPH_TIMEOUT_S
    types: list[str] = []
    while not types and time.monotonic() < deadline:
        types = dict(inspector.node.get_service_names_and_types()).get(args.service, [])
        inspector.spin_for(0.2)
    if types == ["std_srvs/srv/Trigger"]:
        response = inspector.call(Trigger, args.service, Trigger.Request())
    elif types == ["std_srvs/srv/SetBool"]:
        if args.value not in ("true", "false"):
            raise InspectError(f"{args.service} is a SetBool service: give true or false")
        response = inspector.call(SetBool, args.service, SetBool.Request(data=args.value == "true"))
    else:
        raise InspectError(f"{args.service} is {types or 'not available'}; "
                           "only std_srvs Trigger and SetBool services can be called")
    print(f"{args.service}: {'success' if response.success else 'FAILED'}: {response.message}")
    return 0 if response.success else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (of a process: its teardown is bounded by ``TEARDOWN_TIMEOUT_S``)."""
    parser = argparse.ArgumentParser(prog="ibvs_inspect", description=__doc__.splitlines()[0])
    parser.add_argument("--domain-id", type=int, default=None, help="the pipeline's ROS_DOMAIN_ID")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("nodes", help="list nodes")
    sub.add_parser("topics", help="list topics with types and counts")
    echo = sub.add_parser("echo", help="print messages of a topic")
    echo.add_argument("topic")
    echo.add_argument("--count", type=int, default=1)
    echo.add_argument("--timeout", type=float, default=10.0, help="s for the topic to appear and its messages to arrive")
    for name in ("hz", "bw"):
        rate = sub.add_parser(name, help="message rate" if name == "hz" else "bandwidth")
        rate.add_argument("topic")
        rate.add_argument("--window", type=float, default=5.0, help="seconds to measure")
    params = sub.add_parser("params", help="a node's parameters")
    params.add_argument("node")
    setter = sub.add_parser("set", help="set a node's parameter")
    setter.add_argument("node")
    setter.add_argument("name")
    setter.add_argument("value", help="YAML value: 0.5, true, [1, 2], text")
    caller = sub.add_parser("call", help="call a Trigger or SetBool service")
    caller.add_argument("service")
    caller.add_argument("value", nargs="?", default=None, help="true or false (SetBool)")
    args = parser.parse_args(argv)
    from ibvs_common.ros_env import ros_environment

    if args.domain_id is None and not os.environ.get("ROS_DOMAIN_ID", "").isdigit():
        parser.error("give --domain-id or set ROS_DOMAIN_ID to the pipeline's (ibvs_launch prints it)")
    os.environ.update(ros_environment(domain_id=args.domain_id,
                                      log_dir=os.environ.get("ROS_LOG_DIR") or "/tmp/ibvs_inspect_log"))
    inspector = Inspector()
    try:
        if args.command in ("nodes", "topics"):
            inspector.discover()
            if len(inspector.node.get_node_names_and_namespaces()) <= 1:
                print(f"ibvs_inspect: no other node in domain {os.environ['ROS_DOMAIN_ID']}", file=sys.stderr)
                return 1
            if args.command == "nodes":
                for name, namespace in sorted(inspector.node.get_node_names_and_namespaces()):
                    if not name.startswith("ibvs_inspect_"):
                        print(f"{namespace.rstrip('/')}/{name}")
            else:
                for topic, types in sorted(inspector.node.get_topic_names_and_types()):
                    print(f"{topic} [{', '.join(types)}] publishers {inspector.node.count_publishers(topic)}, "
                          f"subscribers {inspector.node.count_subscribers(topic)}")
            return 0
        handlers = {"echo": command_echo, "hz": command_rate, "bw": command_rate, "params": command_params,
                    "set": command_set, "call": command_call}
        return handlers[args.command](inspector, args)
    except InspectError as exc:
        print(f"ibvs_inspect: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        sys.stdout.flush()
        faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT_S, exit=True)
        inspector.close()


if __name__ == "__main__":
    sys.exit(main())
