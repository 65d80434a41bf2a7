"""The top layer: the ``trms`` command (:mod:`.cli` and :mod:`.verbs`), scenario loading
(:mod:`.scenario`), the graph launcher and the ROS launch file, the container that runs nodes
in one process, the in-process and batch engines, and the studies built on them (Monte Carlo,
tuning, the paper's reproduction, identification's workflow)."""
