# SMC: linear surface s = e'' + c2 e' + c1 e, reaching s' = -k sgn(s) (pure sign: the chattering
# baseline). c1, c2: 1/s^2, 1/s; k: rad/s^3 (the switching voltage is k/g, g = the input gain:
# about 0.74 rad/s^3/V for pitch and 5.8-10 for yaw with the seed set). The yaw k is sized for
# the full-fidelity plant: its cross reaction answers u1 with a lead that the tail rotor cannot
# cancel while the main rotor ramps, and a constant-rate reaching law must then win back a
# large s (k below about 15 lets yaw run into its envelope there). docs/control.md explains
# these choices and how they relate to the paper's Table 3.
# c0 > 0 adds the integral term c0 int(e) to the surface (Hurwitz: c2 c1 > c0); 0 is the
# paper's form (docs/control.md section 9).
/trms/controller:
  ros__parameters:
    smc:
      pitch: {c1: 4.0, c2: 4.0, k: 0.6, c0: 0.0}
      yaw: {c1: 4.0, c2: 4.0, k: 15.0, c0: 0.0}
