# What the planners and the policy see of the highway cars (sumo_bridge/sensor.py): noise on each car's front
# position (m), speed (m/s) and acceleration (m/s^2), a latency in ticks (0.2 s each) and dropped detections. The
# ego's own state is exact; the simulation's truth and the episode's metrics never see the noise.
perfect: {}                # the paper's sensing: the truth itself
moderate: {position_sd: 0.5, speed_sd: 0.3, accel_sd: 0.5, latency_ticks: 1, drop_prob: 0.02}
strong: {position_sd: 1.5, speed_sd: 1.0, accel_sd: 1.5, latency_ticks: 2, drop_prob: 0.10}
