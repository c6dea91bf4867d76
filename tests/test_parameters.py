"""The node's parameter services, seen from rclpy as `ros2 param` would use them:
list, describe, get, set (per parameter and atomically), refusals with reasons,
/parameter_events, and a dump of all parameters.

Run (after `cargo build --release`):
    bash launch_scripts/setup_ros_env.sh && source launch_scripts/ros_env.sh
    python -m pytest tests/test_parameters.py -v

Every test gets a fresh node from conftest's `hopper` fixture (private ROS_DOMAIN_ID).
"""

import time

import pytest
from conftest import require

# Not pytest.importorskip: under HOPPER_REQUIRE_ROS a missing module fails the run.
require("rclpy")
require("rcl_interfaces.msg")

from conftest import Recorder, wait_for  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterEvent, ParameterType, ParameterValue  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from rclpy.qos import qos_profile_parameter_events  # noqa: E402

FQN = "/hopper_actuator"
TIMEOUT = 10.0

# Parameters the node declares (config::PARAMETERS, which may grow, plus rclcpp's
# use_sim_time), with their types.
EXPECTED = {
    "supply_pressure": ParameterType.PARAMETER_DOUBLE,
    "tank_pressure": ParameterType.PARAMETER_DOUBLE,
    "valve.rated_flow": ParameterType.PARAMETER_DOUBLE,
    "valve.rated_pressure_drop": ParameterType.PARAMETER_DOUBLE,
    "cylinder.piston_diameter": ParameterType.PARAMETER_DOUBLE,
    "cylinder.rod_diameter": ParameterType.PARAMETER_DOUBLE,
    "cylinder.stroke": ParameterType.PARAMETER_DOUBLE,
    "load.mass": ParameterType.PARAMETER_DOUBLE,
    "load.viscous_friction": ParameterType.PARAMETER_DOUBLE,
    "accumulator.enabled": ParameterType.PARAMETER_BOOL,
    "accumulator.volume": ParameterType.PARAMETER_DOUBLE,
    "accumulator.precharge_pressure": ParameterType.PARAMETER_DOUBLE,
    "accumulator.polytropic_index": ParameterType.PARAMETER_DOUBLE,
    "state_rate_hz": ParameterType.PARAMETER_DOUBLE,
    "real_time_factor": ParameterType.PARAMETER_DOUBLE,
    "use_sim_time": ParameterType.PARAMETER_BOOL,
}


class Params:
    """A parameter client for the node under test (spun by conftest's background executor)."""

    def __init__(self, hopper, client):
        self.hopper, self.node, self.client = hopper, hopper.node, client

    def call(self, future):
        wait_for(future.done, TIMEOUT, "parameter service response")
        return future.result()

    def spin(self, seconds):
        time.sleep(seconds)


@pytest.fixture
def params(hopper):
    client = AsyncParameterClient(hopper.node, FQN)
    assert client.wait_for_services(timeout_sec=TIMEOUT), f"no parameter services on {FQN}"
    return Params(hopper, client)


def get(params, *names):
    return params.call(params.client.get_parameters(list(names))).values


def double(name, v):
    return Parameter(name, Parameter.Type.DOUBLE, v)


def namespaces(names):
    """rclcpp's `prefixes`: each namespace once, in the order the names first show it."""
    out = []
    for n in names:
        if "." in n and n.rsplit(".", 1)[0] not in out:
            out.append(n.rsplit(".", 1)[0])
    return out


def test_list_names_and_prefixes(params):
    client = params.client
    result = params.call(client.list_parameters()).result
    names = list(result.names)
    assert set(EXPECTED) <= set(names)
    assert names == sorted(names)
    assert list(result.prefixes) == namespaces(names)
    assert {"accumulator", "cylinder", "load", "valve"} <= set(result.prefixes)

    acc = params.call(client.list_parameters(prefixes=["accumulator"])).result
    assert sorted(acc.names) == sorted(n for n in names if n.startswith("accumulator."))
    assert list(acc.prefixes) == ["accumulator"]

    top = params.call(client.list_parameters(depth=1)).result
    assert list(top.names) == [n for n in names if "." not in n]
    assert list(top.prefixes) == []

    two = params.call(client.list_parameters(prefixes=["load", "valve"], depth=2)).result
    assert list(two.names) == [n for n in names if n.split(".")[0] in ("load", "valve")]


def test_describe(params):
    client = params.client
    names = ["load.mass", "accumulator.precharge_pressure", "accumulator.enabled", "nope"]
    d = params.call(client.describe_parameters(names)).descriptors
    assert [x.name for x in d] == names

    mass = d[0]
    assert mass.type == ParameterType.PARAMETER_DOUBLE
    assert "[kg]" in mass.description and "range" in mass.description
    assert len(mass.floating_point_range) == 1
    r = mass.floating_point_range[0]
    assert (r.from_value, r.to_value, r.step) == (1e-3, 1e5, 0.0)
    assert not mass.read_only
    assert len(mass.integer_range) == 0

    pre = d[1]
    assert "[Pa]" in pre.description
    assert "supply_pressure" in pre.additional_constraints
    assert "accumulator.enabled" in pre.additional_constraints

    assert d[2].type == ParameterType.PARAMETER_BOOL
    assert len(d[2].floating_point_range) == 0
    # Unknown: a descriptor with the name and no type.
    assert d[3].type == ParameterType.PARAMETER_NOT_SET


def test_get_and_types(params):
    client = params.client
    v = get(params, "supply_pressure", "accumulator.enabled", "use_sim_time", "nope")
    assert v[0].type == ParameterType.PARAMETER_DOUBLE and v[0].double_value == 21e6
    assert v[1].type == ParameterType.PARAMETER_BOOL and v[1].bool_value is True
    assert v[2].type == ParameterType.PARAMETER_BOOL and v[2].bool_value is False
    assert v[3].type == ParameterType.PARAMETER_NOT_SET
    names = ["load.mass", "accumulator.enabled", "x"]
    types = params.call(client.get_parameter_types(names)).types
    assert list(types) == [3, 1, 0]


def test_set_ok_and_integer_for_double(params):
    client = params.client
    res = params.call(client.set_parameters([double("load.viscous_friction", 750.0)])).results
    assert res[0].successful, res[0].reason
    assert get(params, "load.viscous_friction")[0].double_value == 750.0
    # `ros2 param set ... 800` sends an integer: stored as a double.
    res = params.call(
        client.set_parameters([Parameter("load.viscous_friction", Parameter.Type.INTEGER, 800)])
    ).results
    assert res[0].successful, res[0].reason
    v = get(params, "load.viscous_friction")[0]
    assert v.type == ParameterType.PARAMETER_DOUBLE and v.double_value == 800.0


def test_set_rejected_keeps_old_value(params):
    client = params.client
    before = get(params, "load.mass")[0].double_value
    res = params.call(
        client.set_parameters(
            [
                double("load.mass", -1.0),
                Parameter("load.mass", Parameter.Type.STRING, "heavy"),
                double("no.such.parameter", 1.0),
                double("state_rate_hz", 2000.0),  # fine: each parameter on its own
            ]
        ),
    ).results
    assert [r.successful for r in res] == [False, False, False, True]
    assert "out of range" in res[0].reason
    assert res[1].reason.startswith("Wrong parameter type")
    assert "not declared" in res[2].reason
    assert get(params, "load.mass")[0].double_value == before
    assert get(params, "state_rate_hz")[0].double_value == 2000.0

    # Undeclare (ros2 param delete): refused.
    res = params.call(client.delete_parameters(["load.mass"])).results
    assert not res[0].successful and "undeclare" in res[0].reason
    assert get(params, "load.mass")[0].double_value == before


def test_set_atomically_all_or_none(params):
    client = params.client
    pair = ("supply_pressure", "accumulator.precharge_pressure")

    def values():
        return [v.double_value for v in get(params, *pair)]

    def atomically(*batch):
        return params.call(client.set_parameters_atomically(list(batch))).result

    assert values() == [21e6, 92.3e5]
    # A supply below the precharge is refused on its own ...
    res = params.call(client.set_parameters([double("supply_pressure", 5e6)])).results
    assert not res[0].successful and "below supply_pressure" in res[0].reason
    # ... and with one bad entry in the batch, nothing changes.
    bad = atomically(
        double("supply_pressure", 5e6),
        double("accumulator.precharge_pressure", 3e6),
        double("load.mass", -5.0),
    )
    assert not bad.successful and "load.mass" in bad.reason
    assert values() == [21e6, 92.3e5]
    # Together, it is accepted.
    ok = atomically(double(pair[0], 5e6), double(pair[1], 3e6))
    assert ok.successful, ok.reason
    assert values() == [5e6, 3e6]
    # Undeclared name in an atomic batch: rclcpp's reason.
    und = atomically(double("supply_pressure", 6e6), double("x", 1.0))
    assert not und.successful and "not declared" in und.reason
    assert values() == [5e6, 3e6]


def events_of_node(params):
    """A Recorder of /parameter_events, matched with the node's publisher."""
    rec = Recorder(params.node, ParameterEvent, "/parameter_events", qos_profile_parameter_events)
    wait_for(lambda: rec.sub.get_publisher_count() > 0, TIMEOUT, "/parameter_events publisher")
    time.sleep(0.3)  # let the reliable handshake finish
    return rec


def wait_changed(rec, timeout=TIMEOUT):
    def mine():
        return [e for e in rec.snapshot() if e.node == FQN and e.changed_parameters]

    wait_for(lambda: mine(), timeout, f"a ParameterEvent from {FQN}")
    return mine()


def test_parameter_event_after_set(params):
    rec = events_of_node(params)
    res = params.call(params.client.set_parameters([double("real_time_factor", 2.0)])).results
    assert res[0].successful, res[0].reason
    e = wait_changed(rec)[-1]
    assert [p.name for p in e.changed_parameters] == ["real_time_factor"]
    assert e.changed_parameters[0].value.type == ParameterType.PARAMETER_DOUBLE
    assert e.changed_parameters[0].value.double_value == 2.0
    assert len(e.new_parameters) == 0 and len(e.deleted_parameters) == 0
    assert e.stamp.sec > 0

    # A refused set publishes nothing.
    rec.clear()
    res = params.call(params.client.set_parameters([double("real_time_factor", -3.0)])).results
    assert not res[0].successful
    time.sleep(1.0)
    assert [e for e in rec.snapshot() if e.node == FQN] == []

    # An atomic set: one event with every parameter.
    ok = params.call(
        params.client.set_parameters_atomically(
            [
                double("load.mass", 120.0),
                Parameter("load.viscous_friction", Parameter.Type.INTEGER, 900),
            ]
        )
    ).result
    assert ok.successful, ok.reason
    e = wait_changed(rec)[-1]
    assert [(p.name, p.value.double_value) for p in e.changed_parameters] == [
        ("load.mass", 120.0),
        ("load.viscous_friction", 900.0),
    ]


def test_parameter_event_after_node_change(params):
    """optimize_precharge with apply changes parameters through set_internal."""
    rec = events_of_node(params)
    resp = params.hopper.call_optimize(volume=20e-6, apply=True)
    assert resp.success, resp.message
    e = wait_changed(rec, timeout=30.0)[-1]
    changed = {p.name: p.value for p in e.changed_parameters}
    assert changed["accumulator.precharge_pressure"].double_value == resp.optimal_precharge
    assert changed["accumulator.volume"].double_value == 20e-6
    got = get(params, "accumulator.precharge_pressure", "accumulator.volume")
    assert [v.double_value for v in got] == [resp.optimal_precharge, 20e-6]


def test_dump_all(params):
    """What `ros2 param dump` does: list, then get every name (here in batches of 5, see
    test_large_replies)."""
    client = params.client
    names = list(params.call(client.list_parameters()).result.names)
    values, descriptors = [], []
    for i in range(0, len(names), 5):
        batch = names[i : i + 5]
        values += get(params, *batch)
        descriptors += params.call(client.describe_parameters(batch)).descriptors
    assert len(values) == len(descriptors) == len(names)
    dump = {}
    for name, v, d in zip(names, values, descriptors):
        assert d.name == name
        assert v.type == d.type != ParameterType.PARAMETER_NOT_SET, name
        if name in EXPECTED:
            assert v.type == EXPECTED[name], name
        dump[name] = v.bool_value if v.type == ParameterType.PARAMETER_BOOL else v.double_value
    assert dump["cylinder.piston_diameter"] == 0.025
    assert dump["accumulator.volume"] == 4e-5
    assert dump["use_sim_time"] is False


# Replies above one DDS fragment (~1.35 kB): needs the patched RustDDS in vendor/rustdds.
def test_large_replies(params):
    """`ros2 param dump` and `ros2 param describe` of everything use one request each."""
    client = params.client
    names = list(params.call(client.list_parameters()).result.names)
    fut = client.get_parameters(names)
    wait_for(fut.done, TIMEOUT, "get_parameters of all names")
    assert len(fut.result().values) == len(names)
    fut = client.describe_parameters(names)
    wait_for(fut.done, TIMEOUT, "describe_parameters of all names")
    assert len(fut.result().descriptors) == len(names)


def test_raw_message_client(params):
    """A client sending raw rcl_interfaces messages, e.g. with an unset value type."""
    client = params.client
    unset = ParameterValue(type=ParameterType.PARAMETER_NOT_SET)
    msg = ParameterMsg(name="load.mass", value=unset)
    res = params.call(client.set_parameters([msg])).results
    assert not res[0].successful and "undeclare" in res[0].reason


def test_fresh_clients_are_answered(hopper):
    """A script that makes a new parameter client per call (as `ros2 param get` does) and
    asks at once must get every reply: the node holds a reply until it has discovered the
    client's reply reader (src/node/reply.rs). Before that, a reply racing the discovery
    of its reader was lost and the call hung (a CI failure)."""
    for i in range(12):
        client = AsyncParameterClient(hopper.node, FQN)
        assert client.wait_for_services(timeout_sec=TIMEOUT), f"client {i}: no services"
        fut = client.get_parameters(["accumulator.volume", "load.mass"])
        wait_for(fut.done, TIMEOUT, f"client {i}: get_parameters reply")
        values = fut.result().values
        assert [v.double_value for v in values] == [4e-5, 200.0]
