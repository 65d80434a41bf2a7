"""The engines: the graph's cores wired in one process, no ROS. :mod:`.engine` runs one run
period by period in the graph's order (a lockstep graph run reproduces it to the bit);
:mod:`.batch` advances N runs of one configuration together over numpy arrays (Monte Carlo,
tuning). Both take a :class:`.run_config.RunConfig`, built once from a scenario document
(:meth:`.run_config.RunConfig.from_mapping`); nothing here reads a file."""
