"""The studies: what the stack finds out by running the model many times, no ROS.
:mod:`.montecarlo` draws perturbed plants around a scenario and counts how often each law
keeps the control bounds (on the batch engine, here, in worker processes or on a cluster);
:mod:`.tune` searches a law's gains against those draws; :mod:`.reproduce` runs the paper's
cases and judges each of its claims; :mod:`.identify` plans a rig's experiments and fits the
model's parameters to their bags (:mod:`.identify_report` writes what it found). Each takes
scenario documents (mappings, validated here into
:class:`~trms_engines.run_config.RunConfig`) and writes its results; ``trms_bringup`` resolves
the command line's scenario names and overrides and calls them."""
