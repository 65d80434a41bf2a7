# Super-twisting on the linear surface s = e'' + c2 e' + c1 e: s' = -alpha |s|^(1/2) sgn s + w,
# w' = -beta sgn s. alpha: rad^(1/2)/s^2, beta: rad/s^4.
/trms/controller:
  ros__parameters:
    sta:
      pitch: {c1: 4.0, c2: 4.0, alpha: 1.5, beta: 1.1}
      yaw: {c1: 4.0, c2: 4.0, alpha: 3.0, beta: 2.0}
