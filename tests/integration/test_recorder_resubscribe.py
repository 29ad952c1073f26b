"""The recorder re-subscribes a per-tick topic that went silent while the rest flows."""

from __future__ import annotations

from solo_sim_bridge.recorder import RecorderNode


def test_a_silent_topic_with_publishers_is_found_and_others_are_not(ros_context):
    recorder = RecorderNode(context=ros_context)
    try:
        publishers = dict.fromkeys(recorder.counts, 1)
        assert recorder.stalled_topics(publishers) == []  # the first check only takes a snapshot
        for topic in recorder.counts:
            if topic not in ("/joint_commands", "/cmd_vel"):
                recorder.counts[topic] += 10
        assert recorder.stalled_topics(publishers) == ["/joint_commands"]  # cmd_vel may be silent
        # Without a publisher in the graph, silence is not a stuck reader.
        for topic in recorder.counts:
            recorder.counts[topic] += 0 if topic == "/joint_commands" else 10
        assert recorder.stalled_topics({**publishers, "/joint_commands": 0}) == []
        # Nothing flowing at all (start-up, a paused run): no judgement.
        assert recorder.stalled_topics(publishers) == []
        recorder._resubscribe_stalled()  # with the real graph: nothing published, nothing to do
        assert recorder.resubscriptions == 0
    finally:
        recorder.destroy_node()
