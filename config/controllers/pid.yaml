# PID baseline, model-free: u = -(kp e + ki int(e) + kd e'). kp: V/rad, ki: V/(rad s), kd: V s/rad.
/trms/controller:
  ros__parameters:
    pid:
      pitch: {kp: 4.0, ki: 2.0, kd: 3.0}
      yaw: {kp: 1.0, ki: 0.3, kd: 1.0}
