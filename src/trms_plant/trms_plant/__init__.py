"""The model and the simulator. The TRMS dynamics are written once (:mod:`.dynamics`) and
generated into their executable forms (:mod:`.codegen`: Python, numpy and the C kernels); on
them stand the plant core (:mod:`.model`: RK4, the rig's imperfections, sensors, disturbances),
the parameter sets (:mod:`.params`), the linearization the observer needs, and the plant
simulator node (:mod:`.plant_node`), a source of samples built on :mod:`trms_interface`."""
