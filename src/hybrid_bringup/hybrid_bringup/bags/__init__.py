"""rosbag2 bags (MCAP storage, metadata version 9) without rosbag2: pure modules, no rclpy.

:mod:`.writer` stores serialized messages as received, :mod:`.reader` reads them back,
:mod:`.info` summarises a bag, :mod:`.replay` is the replay's timing and :mod:`.typestore`
the message definitions of the installed interfaces. The ROS shells are
``bag_record_node``, ``bag_info_main`` and ``bag_play_node`` (docs/bags.md).
"""

from .info import BagInfo, bag_info, format_info
from .reader import BagMessage, BagReader, BagTopic
from .replay import ReplayOptions, ReplayPlan, plan_replay, zero_header_stamp
from .typestore import InterfaceTypes
from .writer import BAG_VERSION, STORAGE, BagWriter, TopicQos

__all__ = [
    "BAG_VERSION",
    "STORAGE",
    "BagInfo",
    "BagMessage",
    "BagReader",
    "BagTopic",
    "BagWriter",
    "InterfaceTypes",
    "ReplayOptions",
    "ReplayPlan",
    "TopicQos",
    "bag_info",
    "format_info",
    "plan_replay",
    "zero_header_stamp",
]
