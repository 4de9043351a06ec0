"""The bags layer.

Rosbag2 MCAP bags written (:mod:`.writer`), read (:mod:`.reader`, :mod:`.chunkscan` for bulk reads),
repaired (:mod:`.repair`), and the exact CDR of the rig's messages (:mod:`.cdr`). Pure Python on
``mcap`` and ``rosbags``: no ROS, no model.
"""
