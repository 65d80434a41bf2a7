# TRMS physical parameters as the literature takes them from the Feedback 33-949 manual.
# Units as in seed.yaml. The manual gives no centrifugal coefficient; H keeps the seed's value.
name: feedback_33_949
I1: 6.8e-2
I2: 2.0e-2
a1: 0.0135
b1: 0.0924
a2: 0.02
b2: 0.09
Mg: 0.32
B1psi: 6.0e-3
B2psi: 1.0e-3
B1phi: 1.0e-1
B2phi: 1.0e-2
Kgy: 0.05
K1: 1.1
K2: 0.8
T11: 1.1
T10: 1.0
T21: 1.0
T20: 1.0
Tp: 2.0
T0: 3.5
Kc: -0.2
H: 0.0326
