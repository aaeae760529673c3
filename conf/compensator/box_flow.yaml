# The senders' detected cars moved to where their tracks say they are now (latcoop's, after
# CoBEVFlow's region-of-interest motion): each sender detects alone and sends its boxes beside its
# features; the receiver tracks each link's boxes over the k received frames (constant-velocity
# Kalman), gives each box's footprint its predicted displacement and splats the newest map forward,
# vacated cells cleared. No weights of its own: it runs on a trained DiscoNet as it is.
name: box_flow
channels: ${encoder.channels}
history: ${data.history}
range_m: ${data.grid.range}
frame_s: ${latency.frame_s}
score_min: 0.3          # boxes scoring below this are not moved
margin: 1.0             # metres added around each footprint (a car spans 2-3 cells of 2 m)
moving_weight: 20.0     # splatting weight of a cell moving >= 1 cell (a static one: 1)
process_noise: 4.0      # the tracker's white-noise acceleration variance q (m^2/s^4)
measurement_noise: 0.25 # variance r of a detected box centre (m^2)
velocity_variance: 100.0 # initial variance of a new track's velocity (m^2/s^2)
gate: 4.0               # largest centre distance (m) for associating a detection with a track
min_speed: 1.0          # tracks slower than this (m/s) are not moved; 0 = off
heading: true           # move along each box's heading only
