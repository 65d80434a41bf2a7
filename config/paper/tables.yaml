# The seed paper's printed simulation results (MDPI Drones 2024, 8(10), 527), as printed, for
# `trms reproduce` to set beside ours. Table 4: transient figures of case 4.1, without and with
# the disturbance (settling s, rise s, overshoot %, steady-state error rad). Table 6: indices
# (ISE rad^2 s, IAE rad s, ITSE rad^2 s^2, ITAE rad s^2, ||u||, u_avg, e_rms, e_MAE); the paper
# does not say which case or window Table 6 was taken over, and its units are printed
# inconsistently (IAE 1.5e2 for SMC against 1.1e3 for ISMC, which it calls better).
table4:
  smc:
    pitch: {without: [4.5, 4.0, 0.15, 0.005], with: [7.0, 6.0, 0.1, 0.002]}
    yaw: {without: [3.2, 1.0, 0.1, 0.0], with: [6.0, 6.5, 0.12, 0.009]}
  ismc:
    pitch: {without: [2.3, 0.6, 0.08, 0.0], with: [3.1, 1.0, 0.08, 0.0]}
    yaw: {without: [2.9, 0.4, 0.01, 0.0], with: [3.3, 1.1, 0.01, 0.0]}
  tsmc:
    pitch: {without: [3.1, 0.7, 0.085, 0.0], with: [3.3, 1.3, 0.082, 0.0]}
    yaw: {without: [3.1, 0.5, 0.02, 0.0], with: [3.4, 1.2, 0.02, 0.0]}
table6:
  smc:
    pitch: [180, 150, 0.66, 50.55, 100000, 160, 0.0095, 0.020]
    yaw: [350, 90, 0.83, 25.25, 84000, 80, 0.0055, 0.051]
  ismc:
    pitch: [120, 1100, 0.19, 25.1, 900, 125, 0.0011, 0.0015]
    yaw: [225, 800, 0.80, 13.55, 810, 29, 0.0012, 0.0049]
  tsmc:
    pitch: [123, 1400, 0.50, 26.5, 900, 135, 0.0045, 0.0060]
    yaw: [285, 880, 0.75, 19.65, 820, 40, 0.0017, 0.0058]
