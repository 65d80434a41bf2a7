# TRMS physical parameters: the seed paper's Table 2 as printed (MDPI Drones 2024, 8(10), 527).
# Units: inertia kg m^2, moments N m, friction N m s/rad (viscous) and N m (Coulomb),
# time constants s, rotor gains per volt. H is the seed's 0.0326 coefficient of the
# (H/2) sin(2 psi) phi'^2 centrifugal term.
name: seed
I1: 6.7e-2
I2: 2.1e-2
a1: 0.0
b1: 0.09
a2: 0.03
b2: 0.092
Mg: 0.5
B1psi: 6.0e-4
B2psi: 1.0e-2
B1phi: 1.0e-3
B2phi: 1.0e-2
Kgy: 0.04
K1: 1.1
K2: 2.0
T11: 2.0
T10: 1.0
T21: 1.5
T20: 1.0
Tp: 2.0
T0: 3.0
Kc: -0.5
H: 0.0326
