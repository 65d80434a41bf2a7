"""The reference generators and the sliding-mode control laws (SMC, ISMC, TSMC) for the
TRMS: pure cores (:mod:`.reference`, :mod:`.sliding`, :mod:`.laws`) that take time and step as
arguments, their parameter table (:mod:`.node_parameters`), and the thin controller and
reference nodes that convert messages, call the cores and publish."""
