"""Real laser logs in: CARMEN logs and ROS 1/2 bags, read into the toolkit's own types.

File formats stop here: every reader returns one :class:`LaserLog` (scans as
:class:`~setfusion.world.laser.Scan`, poses in inches and radians), and nothing below this
package knows about files. :func:`read_log` picks the reader by the path's content.
"""

from .carmen import read_carmen
from .logs import log_format, read_log
from .records import LaserLog, LogScan, PoseTrack
from .rosbag import carmen_to_rosbag2, read_rosbag, yaw_of

__all__ = [
    "LaserLog",
    "LogScan",
    "PoseTrack",
    "carmen_to_rosbag2",
    "log_format",
    "read_carmen",
    "read_log",
    "read_rosbag",
    "yaw_of",
]
