"""Bursts (issue 12, item 2): a 3-hop command at real_time_factor 0 publishes its ~640
samples per stream at once. The subscriber (default QoS of `ros2 topic echo`, depth of
one hop) gets every sample. Whether its sockets dropped datagrams on the way depends on
how fast this machine drains them (before the send window, vendor/rustdds/PATCHED.md item
4, the burst overflowed the receive buffer on every command and the lost tail waited for
the next heartbeat): a rate, so it is printed here and measured by tests/burst.py, with
the times, not asserted."""

import burst
import conftest


def test_three_hop_burst_arrives_whole_without_socket_drops():
    depth, conftest.STATE_QOS.depth = conftest.STATE_QOS.depth, 1000  # one 3-hop burst fits
    ros = conftest.Ros(single_threaded=True)
    h = burst.vertical(ros)
    try:
        h.jump()  # warm-up
        for _ in range(3):
            _, _, _, published, fewest, dropped = burst.one_command(h)
            assert published > 500, published  # 3 hops of ~210 samples per stream
            assert fewest == published
            print(f"{published} samples per stream, {dropped} datagrams dropped at the sockets")
    finally:
        h.stop()
        ros.shutdown()
        conftest.STATE_QOS.depth = depth
