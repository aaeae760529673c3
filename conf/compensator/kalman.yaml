# Late collaboration: track the neighbours' boxes over their k received frames and predict them to
# the present with a constant-velocity Kalman filter (no trainable parameters; pair with fuser=late).
name: kalman
process_noise: 4.0       # white-noise acceleration variance q (m^2/s^4)
measurement_noise: 0.25  # variance r of a detected box centre (m^2)
velocity_variance: 100.0 # initial variance of a new track's velocity (m^2/s^2); it starts at 0
gate: 4.0                # largest centre distance (m) for associating a detection with a track
max_coast: 0             # also output tracks missed for up to this many of the newest frames
min_speed: 3.0           # static prior: tracks slower than this (m/s) are not moved; 0 = off
heading: false           # predict along each box's heading only (the filtered velocity projected on its yaw axis)
memory: 0                # latcoop stream: received messages kept per link and filtered over (0: the window's k)
