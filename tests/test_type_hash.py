"""RIHS01 type hashes on the wire (issue 12, item 3): every endpoint hopper_node creates
announces its type's hash in USER_DATA as rmw_fastrtps does, so `ros2 topic info -v`
shows it (it showed `INVALID`). Checked here from rclpy's graph
(`get_publishers_info_by_topic` / `get_subscriptions_info_by_topic`, the calls behind
`ros2 topic info -v`) against the hashes rosidl generated into each package's
share/<pkg>/<msg|srv>/<Type>.json."""

import json
from pathlib import Path

from conftest import require

require("rclpy")
require("hopper_actuator.msg")
ament = require("ament_index_python.packages")

from conftest import wait_for  # noqa: E402

NODE = "hopper_actuator"


def rosidl_hash(dds_type):
    """rosidl's hash of a DDS type name (`pkg::msg::dds_::T_`, `pkg::srv::dds_::S_Request_`)."""
    pkg, kind, _, name = dds_type.split("::")
    name = name.removesuffix("_")
    ros_type = f"{pkg}/{kind}/{name}"
    if kind == "srv":
        base = name.removesuffix("_Request").removesuffix("_Response")
    elif kind == "action":
        # Hop_SendGoal_Request, Hop_FeedbackMessage, ...: all in share/<pkg>/action/Hop.json.
        base = name.split("_")[0]
    else:
        base = name
    try:
        share = Path(ament.get_package_share_directory(pkg))
    except ament.PackageNotFoundError:
        # No wheel on PyPI (tf2_msgs): the rosbags typestore's independent RIHS01
        # implementation, which agrees with rosidl on every type both know.
        from rosbags.typesys import Stores, get_typestore

        return get_typestore(Stores.LATEST).hash_rihs01(ros_type)
    path = share / kind / f"{base}.json"
    hashes = {h["type_name"]: h["hash_string"] for h in json.loads(path.read_text())["type_hashes"]}
    return hashes[ros_type]


def node_endpoints(node, ns):
    """(topic, kind, dds type, hash) of every endpoint of the hopper node's participant."""
    out = []
    for topic, _types in node.get_topic_names_and_types(no_demangle=True):
        for kind, infos in (
            ("publisher", node.get_publishers_info_by_topic(topic, no_mangle=True)),
            ("subscription", node.get_subscriptions_info_by_topic(topic, no_mangle=True)),
        ):
            for i in infos:
                if i.node_name == NODE and i.node_namespace == "/":
                    out.append((topic, kind, i.topic_type, str(i.topic_type_hash)))
    return out


def test_every_endpoint_announces_rosidls_type_hash(hopper):
    n = hopper.node
    # The node's own topics, its services (rq/ and rr/ topics), /rosout, /parameter_events.
    expected_topics = {
        "rt/hopper_actuator/pressures", "rt/hopper_actuator/flows",
        "rt/hopper_actuator/piston_state", "rt/hopper_actuator/jump_result",
        "rt/hopper_actuator/jump", "rt/rosout", "rt/parameter_events",
        "rq/hopper_actuator/optimize_prechargeRequest", "rr/hopper_actuator/optimize_prechargeReply",
        "rq/hopper_actuator/get_parametersRequest", "rr/hopper_actuator/get_parametersReply",
        "rq/hopper_actuator/set_parameters_atomicallyRequest",
        "rr/hopper_actuator/describe_parametersReply", "rq/hopper_actuator/list_parametersRequest",
        "rr/hopper_actuator/get_parameter_typesReply", "rq/hopper_actuator/set_parametersRequest",
        # ~/hop (its three services, feedback and status), ~/stop, /diagnostics.
        "rq/hopper_actuator/hop/_action/send_goalRequest", "rr/hopper_actuator/hop/_action/send_goalReply",
        "rq/hopper_actuator/hop/_action/get_resultRequest", "rr/hopper_actuator/hop/_action/get_resultReply",
        "rq/hopper_actuator/hop/_action/cancel_goalRequest", "rr/hopper_actuator/hop/_action/cancel_goalReply",
        "rt/hopper_actuator/hop/_action/feedback", "rt/hopper_actuator/hop/_action/status",
        "rq/hopper_actuator/stopRequest", "rr/hopper_actuator/stopReply", "rt/diagnostics",
    }
    wait_for(lambda: expected_topics <= {t for t, *_ in node_endpoints(n, "/")}, 10,
             "the node's endpoints in the rclpy graph")
    endpoints = node_endpoints(n, "/")
    wrong = [(t, k, ty, h, rosidl_hash(ty)) for t, k, ty, h in endpoints if h != rosidl_hash(ty)]
    assert not wrong, "\n".join(map(str, wrong))
    # Not one INVALID / zero hash slipped through as "equal".
    assert all(h.startswith("RIHS01_") and len(h) == 71 for *_, h in endpoints), endpoints
    assert len(endpoints) >= 31, endpoints
    # The action's endpoints carry the hashes rosidl generated for its parts.
    types = {t: ty for t, _, ty, _ in endpoints}
    assert types["rq/hopper_actuator/hop/_action/send_goalRequest"] == \
        "hopper_actuator::action::dds_::Hop_SendGoal_Request_"
    assert types["rt/hopper_actuator/hop/_action/feedback"] == "hopper_actuator::action::dds_::Hop_FeedbackMessage_"
