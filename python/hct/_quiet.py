"""OpenCV and its FFmpeg backend print to stderr when hct probes a file that is not a
video (``[mp3 @ 0x...] Failed to find two consecutive MPEG audio frames``). hct turns
a failed probe into its own one-line error, so their messages only confuse.

The levels are read when OpenCV loads its FFmpeg backend, so this runs when hct is
imported, before hct imports cv2. A value the user set is kept; when cv2 was imported
before hct, OpenCV keeps its own levels.
"""

import os

os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET
os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")
