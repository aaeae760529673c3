# Pose error independent per agent and frame (OpenCOOD / HEAL: 0.2 m and 0.2 deg standard deviations).
# Applied to the pose each neighbour reports with its message (in its own frame: x along its heading,
# y to its left), never to ground truth.
name: gaussian
std_x_m: 0.2      # standard deviation (metres) of the error along the agent's heading
std_y_m: 0.2      # standard deviation (metres) of the error across the agent's heading
std_yaw_deg: 0.2  # standard deviation (degrees) of the heading error
ego: false        # true: the ego's own pose at t is perturbed too (false: exact)
seed: 0           # seed of the error draws (independent of channel.seed)
