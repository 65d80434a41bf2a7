"""The state estimation of the TRMS: the URED differentiator and the nonlinear observer
(pure cores in :mod:`.estimator`), their parameter table (:mod:`.node_parameters`), and the
estimator node that feeds the controller when its state source is not the simulator's truth."""
