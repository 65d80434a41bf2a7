"""The bottom layer, imported by every other package and importing none of them: the
project's conventions (topic names, message layouts, units, the CDR codec), configuration files
and parameter tables (:mod:`.parameters`, :mod:`.source_parameters`), elementary arithmetic,
timing, the start gate's logic, and the ROS glue every node uses, each ROS-facing module named
``ros_*`` (entry point, executor, spinner, parameter services, QoS, diagnostics, messages)."""
