# Super-twisting on the linear surface s = e'' + c2 e' + c1 e: s' = -alpha |s|^(1/2) sgn s + w,
# w' = -beta sgn s. alpha: rad^(1/2)/s^2, beta: rad/s^4.
# c0 > 0 adds the integral term c0 int(e) to the surface (Hurwitz: c2 c1 > c0); 0 is the
# paper's form (docs/control.md section 9).
/trms/controller:
  ros__parameters:
    sta:
      pitch: {c1: 4.0, c2: 4.0, alpha: 1.5, beta: 1.1, c0: 0.0}
      yaw: {c1: 4.0, c2: 4.0, alpha: 3.0, beta: 2.0, c0: 0.0}
