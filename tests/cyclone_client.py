"""Eclipse Cyclone DDS as a client of the node: the package's types in Cyclone's
IDL-in-Python, the reliable QoS the node's endpoints match, and a client that commands
jumps and takes the state streams and results in batches. Used by
tests/test_interop_cyclone.py (RTPS against a second DDS vendor), tests/fault_client.py
(the fault tests' Cyclone client) and tests/soak.py (a reader that keeps up with 3 kHz of
samples, which rclpy's executor does not)."""

import threading
import time
from dataclasses import dataclass

import cyclonedds.idl.annotations as annotate
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


# The ROS 2 types as DDS sees them: module path pkg::msg::dds_, a trailing underscore,
# final extensibility (plain CDR), fields in .msg order.
@dataclass
@annotate.final
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
@annotate.final
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
@annotate.final
class JumpCommand(IdlStruct, typename="hopper_actuator::msg::dds_::JumpCommand_"):
    header: Header
    mode: uint8
    target: float64
    hops: uint32
    auto_precharge: bool


@dataclass
@annotate.final
class Pressures(IdlStruct, typename="hopper_actuator::msg::dds_::Pressures_"):
    header: Header
    jump_id: uint32
    time: float64
    supply: float64
    chamber_a: float64
    chamber_b: float64
    gas: float64
    tank: float64


@dataclass
@annotate.final
class JumpResult(IdlStruct, typename="hopper_actuator::msg::dds_::JumpResult_"):
    header: Header
    jump_id: uint32
    success: bool
    message: str
    end_reason: str
    takeoff_velocity: float64
    kinetic_energy: float64
    supply_energy: float64
    energy_residual: float64
    work_amplification: float64
    separation_time: float64
    separation_position: float64
    peak_power: float64
    precharge_pressure: float64
    accumulator_volume: float64
    accumulator_enabled: bool
    peak_chamber_a_pressure: float64
    peak_chamber_b_pressure: float64
    peak_gas_pressure: float64
    sample_count: uint32
    mode: uint8
    target: float64
    hop: uint32
    hops: uint32
    apex_height: float64
    peak_landing_force: float64
    landing_energy_recovered: float64


@dataclass
@annotate.final
class Flows(IdlStruct, typename="hopper_actuator::msg::dds_::Flows_"):
    header: Header
    jump_id: uint32
    time: float64
    valve: float64
    accumulator: float64
    chamber_a: float64
    chamber_b: float64
    gas_volume: float64


@dataclass
@annotate.final
class PistonState(IdlStruct, typename="hopper_actuator::msg::dds_::PistonState_"):
    header: Header
    jump_id: uint32
    time: float64
    position: float64
    velocity: float64
    acceleration: float64
    force: float64
    power: float64
    valve_opening: float64
    in_contact: bool
    phase: uint8
    height: float64


def qos(durability, depth):
    """Reliable (1 s blocking), the durability and keep_last(depth): what the node offers."""
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        durability,
        Policy.History.KeepLast(depth),
    )


STATE_TYPES = {"pressures": Pressures, "flows": Flows, "piston_state": PistonState}


class Client:
    """A Cyclone DDS participant on `domain` with readers of the node's state `streams`
    (reliable, volatile, keep_last 5000) and ~/jump_result (transient local, 10), and a
    ~/jump writer. A thread takes what arrived every 2 ms and hands each state sample to
    on_sample(stream, msg) and each result to on_result(msg). An instance state change
    (e.g. the node's writer lost when its lease expired) comes as an InvalidSample with no
    fields: it is skipped."""

    def __init__(self, domain, ns, streams, on_sample, on_result):
        dp = DomainParticipant(domain)
        dds_ns = "rt" + ns
        vol = qos(Policy.Durability.Volatile, 5000)
        self.readers = {
            name: DataReader(dp, Topic(dp, f"{dds_ns}/{name}", STATE_TYPES[name]), qos=vol)
            for name in streams
        }
        self.result_reader = DataReader(dp, Topic(dp, f"{dds_ns}/jump_result", JumpResult),
                                        qos=qos(Policy.Durability.TransientLocal, 10))
        self.writer = DataWriter(dp, Topic(dp, f"{dds_ns}/jump", JumpCommand),
                                 qos=qos(Policy.Durability.Volatile, 10))
        self.dp = dp
        self.on_sample, self.on_result = on_sample, on_result
        self.stop = False
        self.thread = threading.Thread(target=self._poll, daemon=True)
        self.thread.start()

    def _poll(self):
        while not self.stop:
            for name, r in self.readers.items():
                got = [m for m in r.take(N=10000) if hasattr(m, "jump_id")]
                if got:
                    self.on_sample(name, got)
            for m in self.result_reader.take(N=100):
                if hasattr(m, "jump_id"):
                    self.on_result(m)
            time.sleep(0.002)

    def matched(self):
        return (len(self.writer.get_matched_subscriptions()) > 0
                and all(len(r.get_matched_publications()) > 0 for r in self.readers.values())
                and len(self.result_reader.get_matched_publications()) > 0)

    def jump(self, target, mode=0, hops=0):
        """A JumpCommand: max effort by default, `target` echoed in its result."""
        self.writer.write(JumpCommand(Header(Time(0, 0), ""), mode, float(target), hops, False))

    def close(self):
        self.stop = True
        self.thread.join(timeout=5)
