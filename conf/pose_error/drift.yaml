# Pose error correlated in time, as a localiser drifts: per agent and axis a stationary
# Ornstein-Uhlenbeck process; errors m frames (0.2 s each) apart have correlation
# exp(-0.2 m / time_constant_s). Applied to the pose each neighbour reports, never to ground truth.
name: drift
time_constant_s: 5.0  # correlation time (seconds) of the drift, > 0
std_x_m: 0.2          # standard deviation (metres) of the stationary error along the agent's heading
std_y_m: 0.2          # standard deviation (metres) of the stationary error across the agent's heading
std_yaw_deg: 0.2      # standard deviation (degrees) of the stationary heading error
ego: false            # true: the ego's own pose at t is perturbed too (false: exact)
seed: 0               # seed of the error draws (independent of channel.seed)
