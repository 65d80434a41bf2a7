"""The QoS profiles of the TRMS topics, one definition for every node.
"""
from __future__ import annotations

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy


# -- QoS profiles of the TRMS topics, one definition for every node ----------------------------
# Reliable, and a second of history at 1 kHz: a reliable writer can only resend what its
# history still holds, so a reader that lost a packet under load (shared-memory queues do
# overflow on a busy two-core machine) needs the writer to keep it long enough.
SENSOR_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)


# What a node subscribes with where it does not pair every message by stamp (the plant's
# commands, realtime inputs): reliable, and a tenth of a second of backlog (a reader keeps up or
# the loop is lost anyway). Not deeper: Fast DDS walks a reader's history on every delivery, so
# a deep reader costs its publisher (docs/performance.md). Readers that pair by stamp (lockstep,
# replay) take SENSOR_QOS, as deep as the writers.
READER_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)


# For realtime consumers that want the newest sample only (the controller): reliable, keep last 1.
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)


# For subscribers that watch rather than control (observers, recorders): a slow reader must
# not lose samples while it catches up, so its history holds a minute at 1 kHz.
MONITOR_QOS = QoSProfile(depth=60000, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
