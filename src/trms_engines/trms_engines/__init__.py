"""The engines: the graph's cores wired in one process, no ROS. :mod:`.engine` runs one run
period by period in the graph's order (a lockstep graph run reproduces it to the bit);
:mod:`.batch` advances N runs of one configuration together over numpy arrays (Monte Carlo,
tuning). Both take a :class:`.run_config.RunConfig`, which ``trms_bringup.scenario`` builds once
from a scenario file; nothing here reads a scenario."""
