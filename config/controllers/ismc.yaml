# ISMC: integral surface s = e'' + a2 e' + a1 e + a0 int(e) (Hurwitz: a2 a1 > a0), reaching
# s' = -eta sat(s/boundary) - zeta s. Triple surface pole at -2 (a2 6, a1 12, a0 8).
# eta: rad/s^3, zeta: 1/s, boundary: rad/s^2.
/trms/controller:
  ros__parameters:
    ismc:
      pitch: {a0: 8.0, a1: 12.0, a2: 6.0, eta: 0.4, zeta: 1.5, boundary: 0.15}
      yaw: {a0: 8.0, a1: 12.0, a2: 6.0, eta: 2.0, zeta: 7.0, boundary: 0.1}
