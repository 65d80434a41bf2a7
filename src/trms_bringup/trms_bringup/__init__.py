"""The top layer: the ``trms`` command (:mod:`.cli` and :mod:`.verbs`), scenario loading
(:mod:`.scenario`: a file found by name, the command line's overrides, a graph's own checks),
the graph launcher (:mod:`.graph_spec`, :mod:`.graph_launch`) and the ROS launch file, the
container that runs nodes in one process, and the drivers the tests and benches steer a graph
with. The engines (``trms_engines``) and the studies (``trms_studies``) live below it."""
