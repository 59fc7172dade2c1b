"""ROS 1 bags, ROS 2 bags (sqlite3 and MCAP storage) and MCAP files as frame sources.

Needs the optional extra ``pip install 'hull-census[ros]'`` (the pure-Python
``rosbags`` package), imported only when a bag is opened. :func:`hct.io.read_sequence`
hands bags here; use it rather than :func:`read_bag` directly.

Examples
--------
>>> import hct
>>> seq = hct.read_sequence("run.bag", topic="/camera/image_raw", odometry="/odom")  # doctest: +SKIP
>>> f = next(iter(seq))                                                           # doctest: +SKIP
>>> f.timestamp, f.pose                   # header stamp (s), (x m, y m, yaw rad)  # doctest: +SKIP
(1700000000.1, (0.0, 0.0, 0.0))
"""

from .bag import BagError, BagInfo, TopicSummary, bag_info, folder_hint, is_bag, storage_kind
from .images import ENCODINGS, IMAGE_TYPES, UnsupportedImageError
from .odometry import ODOMETRY_TYPES, PoseTrack
from .reader import BagSequence, OdometryLossWarning, read_bag

__all__ = [
    "BagError",
    "BagInfo",
    "BagSequence",
    "ENCODINGS",
    "IMAGE_TYPES",
    "ODOMETRY_TYPES",
    "OdometryLossWarning",
    "PoseTrack",
    "TopicSummary",
    "UnsupportedImageError",
    "bag_info",
    "folder_hint",
    "is_bag",
    "read_bag",
    "storage_kind",
]
