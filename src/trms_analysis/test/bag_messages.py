"""Messages for the bag tests (trms_analysis' reader and writer): rosbags' types, a
JointState and a JointTrajectory built from plain values."""
import numpy as np

from trms_analysis.bagwriter import typestore

TS = typestore()
T = TS.types
JS = 'sensor_msgs/msg/JointState'
JT = 'trajectory_msgs/msg/JointTrajectory'


def joint_state(sec, nsec, names, pos, vel, eff, frame=''):
    return T[JS](header=T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec), frame_id=frame),
        name=list(names), position=np.array(pos, dtype=float),
        velocity=np.array(vel, dtype=float), effort=np.array(eff, dtype=float))


def trajectory(sec, vals):
    pt = T['trajectory_msgs/msg/JointTrajectoryPoint']
    dur = T['builtin_interfaces/msg/Duration']
    points = [pt(positions=np.array(v[:2]), velocities=np.array(v[2:4]),
                 accelerations=np.array(v[4:6]), effort=np.array([]),
                 time_from_start=dur(sec=0, nanosec=k * 1_000_000)) for k, v in enumerate(vals)]
    return T[JT](header=T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=7), frame_id=''),
        joint_names=['pitch', 'yaw'], points=points)
