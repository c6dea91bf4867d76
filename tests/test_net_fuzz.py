"""Network-level fuzzing (issue 12, item 6b) as a test: 100,000 mutated RTPS datagrams to
the node's own unicast ports on 127.0.0.1 (tests/net_fuzz.py), then a jump from a fresh
process. Before the bounded HEARTBEAT/GAP handling (vendor/rustdds/PATCHED.md item 7)
this campaign took the node to ~2 GB RSS and a stuck event loop."""

import net_fuzz


def test_node_survives_100k_mutated_datagrams():
    out = net_fuzz.run(datagrams=100_000, seconds=120.0, rate=5000.0)
    assert out["sent"] == 100_000, out["sent"]
    # The campaign must have reached the node, not just the kernel's drop counter: measured
    # 75k of 100k read; 5k keeps 10x below a loaded machine's ~50k (the node reads less
    # when it gets less CPU, and the kernel drops the rest).
    read = out["sent"] - out["dropped"]
    assert read >= 5_000, f"only {read} of {out['sent']} datagrams were read by the node"
    assert out["alive"]
    # Memory bounded: the node starts at ~16 MiB; 1.9-2.2 GB before the fix.
    grown = out["rss1_kib"] - out["rss0_kib"]
    assert grown < 32 * 1024, f"RSS grew {grown} KiB over the campaign: {out['rss_trace']}"
    # The jump after is right: the same takeoff, to the last digit, as the one before.
    after = out["after"]
    assert after is not None, out["after_output"]
    assert after["success"] == "True"
    assert float(after["takeoff_velocity"]) == out["before"].takeoff_velocity
    assert out["stopped_by_sigint"]
