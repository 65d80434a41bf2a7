"""``/diagnostics`` as the nodes publish it, and their one-line summaries.
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue


def summary_line(t: float, steps: int, values: dict) -> str:
    """One line of a node's periodic summary: ``t = 10.0 s, 10000 steps, key value, ...``."""
    return f't = {t:.1f} s, {steps} steps, ' + ', '.join(f'{k} {v}' for k, v in values.items())


def diagnostic_status(name: str, hardware_id: str, level: int, message: str,
                      values: dict) -> DiagnosticStatus:
    """One DiagnosticStatus; ``values`` are formatted with ``str`` (floats with repr)."""
    st = DiagnosticStatus()
    st.name = name
    st.hardware_id = hardware_id
    st.level = bytes([level])
    st.message = message
    st.values = [KeyValue(key=k, value=v if isinstance(v, str) else repr(v))
                 for k, v in values.items()]
    return st


OK, WARN, ERROR = 0, 1, 2
