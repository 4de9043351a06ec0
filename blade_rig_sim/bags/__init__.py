"""The bags layer: rosbag2 MCAP bags, with no ROS and no model.

Bags written (:mod:`.writer`, their ``metadata.yaml``: :mod:`.metadata`), read (:mod:`.reader`;
:mod:`.chunkscan` for bulk reads, :mod:`.filesummary` for what one file holds), repaired
(:mod:`.repair`; an MCAP file without its end sealed: :mod:`.seal`), and the exact CDR of the
rig's messages (:mod:`.cdr`). Pure Python on ``mcap`` and ``rosbags``.
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
