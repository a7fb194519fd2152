"""QoS profiles shared by the graph."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# State that a late joiner must see at once (link state, e-stop latch): transient local, depth 1.
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Streams at the sensor or control rate: reliable, and a queue of a few seconds at 125 Hz so that a
# reader starved of CPU for a moment (the estimator one-to-one, the recorder) catches up without loss.
STREAM = QoSProfile(depth=500, history=HistoryPolicy.KEEP_LAST,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
