# TSMC: terminal surface s = e'' + c2 e' + c1 e + beta sig^gamma(e) (0 < gamma < 1, nonsingular
# inside |e| < eps), reaching s' = -k sat(s/boundary) - zeta s ("softened" terminal sliding, as the
# paper's section 4.2 describes; boundary 0 is the pure sign). gamma = 0.6 is the paper's
# q1/p1 = 0.3/0.5; zeta the paper's 3 and 3.9.
# c0 > 0 adds the integral term c0 int(e) to the surface (Hurwitz: c2 c1 > c0); 0 is the
# paper's form (docs/control.md section 9).
/trms/controller:
  ros__parameters:
    tsmc:
      pitch: {c1: 4.0, c2: 4.0, beta: 1.0, gamma: 0.6, eps: 0.01, k: 0.4, zeta: 3.0, boundary: 0.1,
              c0: 0.0}
      yaw: {c1: 4.0, c2: 4.0, beta: 1.0, gamma: 0.6, eps: 0.01, k: 2.0, zeta: 3.9, boundary: 0.1,
            c0: 0.0}
