"""What a bag reader may use: decoded, validated and gated messages, and a count of the rest.

A bag holds what was on the wire, forged and broken messages included. Every bag reader
(report, bag checks, chaos and fuzz judges) decodes through :class:`UsableMessages`: a
message that does not deserialize, fails validation (:mod:`omni_robot.messages`) or is
refused by the plausibility gate (:mod:`omni_robot.plausibility`, keyed by topic and
``child_frame_id``, judged at the message's log time) is skipped and counted per topic and
reason. A reader fails only when nothing usable is left.
"""

from collections import Counter

import yaml

from formation_broadcast.formation import Offset
from omni_robot.messages import (MessageRejected, pose_velocity_from_odometry,
                                 stamp_to_seconds)
from omni_robot.plausibility import GateSettings, PlausibilityGate


def matches(topic, relative):
    """Whether the recorded ``topic`` is ``relative`` (``'formation/run_info'``,
    ``'leader/reference'``) in whatever namespace the formation ran."""
    return topic.endswith('/' + relative.lstrip('/'))


def robot_of(topic):
    """The robot of a recorded per-robot topic: ``/[ns/]<robot>/<leaf>``."""
    return topic.split('/')[-2]


class UsableMessages:
    """Decoder and filter of one pass over a bag; ``skipped`` counts ``(topic, reason)``.

    Parameters
    ----------
    twist_frames : mapping of str to str, optional
        Frame of each Odometry topic's twist (:func:`formation_broadcast.bag.twist_frames`);
        a topic not in it is read as body frame.
    settings : GateSettings
        The plausibility gate's settings (the nodes' defaults unless given).
    """

    def __init__(self, twist_frames=None, settings=GateSettings()):
        self.twist_frames = dict(twist_frames or {})
        self.gate = PlausibilityGate(settings)
        self.skipped = Counter()
        self.pending = {}

    def skip(self, topic, reason):
        """Count one unusable message of ``topic``."""
        self.skipped[(topic, reason)] += 1

    def decode(self, topic, data, message_type):
        """The deserialized message, or None (counted ``undecodable``)."""
        from rclpy.serialization import deserialize_message
        try:
            return deserialize_message(data, message_type)
        except Exception:  # noqa: BLE001 - any malformed CDR; rclpy raises several types
            self.skip(topic, 'undecodable')
            return None

    def states(self, topic, msg, log_time_s):
        """Usable ``[(stamp_s, pose, velocity)]`` of an Odometry message of a robot's state.

        Empty when the message is invalid or gated; on a (re-)acquisition the consistent
        messages refused while acquiring come first.
        """
        try:
            pose, velocity = pose_velocity_from_odometry(
                msg, twist_frame=self.twist_frames.get(topic, 'body'))
        except MessageRejected as error:
            self.skip(topic, error.reason)
            return []
        stamp_s = stamp_to_seconds(msg.header.stamp)
        sender = f'{topic}:{msg.child_frame_id}'
        verdict = self.gate.check(sender, stamp_s, pose, velocity, log_time_s)
        pending = self.pending.setdefault(sender, [])
        if not verdict.accepted:
            self.skip(topic, verdict.reason)
            pending.append(verdict.reason)
            return []
        # The refusals that (re-)acquired the sender are used after all: uncount them.
        for reason in pending[len(pending) - len(verdict.earlier):]:
            self.skipped[(topic, reason)] -= 1
        pending.clear()
        return [*verdict.earlier, (stamp_s, pose, velocity)]

    def run_info(self, topic, text):
        """The monitor's run_info mapping from its YAML, or None (counted ``bad_run_info``)."""
        try:
            info = yaml.safe_load(text)
            for follower in info['followers'].values():
                Offset(*follower['offset'], frame=follower['frame'])
            float(info['rate_hz']), float(info['steady_from_s'])
            str(info['leader']), str(info['scenario'])
        except (yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError):
            self.skip(topic, 'bad_run_info')
            return None
        return info

    def summary(self):
        """``{topic: {reason: count}}`` of every skipped message, sorted."""
        table = {}
        for (topic, reason), count in sorted(self.skipped.items()):
            if count > 0:  # refusals later used (an acquisition) were uncounted
                table.setdefault(topic, {})[reason] = count
        return table

