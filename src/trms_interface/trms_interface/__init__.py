"""The hardware-interface layer: what every source of samples shares, the simulator node
(``trms_plant``) and the hardware bridge (``trms_bridge``) alike, so that neither imports the
other. :mod:`.safety` is the safety supervisor (input clamp, command watchdog, angle envelope,
latched faults; pure, no ROS); :mod:`.source_node_base` the ROS node base both sources derive
from (the start gate, the live safety parameters, the fault services and topics). The
parameters both declare are :mod:`trms_common.source_parameters`."""
