# Feature-attention symbiotic estimation (Table 1 row E): feature + attention branches, no TM.
name: fase
channels: ${encoder.channels}
history: ${data.history}
hidden: 8               # hidden/cell channels of each conv-LSTM branch (CPU preset; the paper preset uses 64)
scales: 2               # pyramid levels of the gate convs (1 = plain conv-LSTM, "single-scale"; paper preset 3)
kernel_size: 3          # odd kernel of the gate convs
time_modulation: false  # blend with the newest received map by a learnt, latency-aware confidence
max_tau: ${latency.max_tau} # latency (frames) that maps to 1.0 in the time-modulation latency map
modulation_hidden: 16   # channels of the time-modulation CNNs m_F / m_W
residual: true          # estimate = newest map + learnt change, zero-initialised (starts equal to none); false: the paper's d_F(h)
frame_differences: true # the LSTM also reads F(t) - F(t-1): the motion is in the differences
confidence_bias: -2.0   # initial logit of the time-modulation confidence M (-2: M = 0.12, trust the stale map first)
input_width: 16         # a 1x1 conv squeezes the LSTM input to this many channels (0 = none, the paper's form; the gate convs cost scales with it)
warp: true              # also decode a flow and move the newest map along it (plus the change); false: the change alone
max_flow: 2.0           # largest flow of one step, cells per frame (tanh bound; 2 cells of 2 m per 0.2 s = 20 m/s)
correlation: 0          # radius (cells) of the cost volume of each frame against the previous one, read by the LSTM; 0 = none
warp_state: false       # with warp: the roll-out also moves the LSTM states along each step flow, so the memory of a car travels with it
erase: false            # with warp: a learnt gate (1 at the start) clears the cells a car has left in the moved map
shared_squeeze: true    # FASE/SyncNet with input_width: both branches read one squeezed input (false: each its own 1x1 squeeze)
fuse_attention: true    # FASE/SyncNet: the fuser uses the estimated attention W~ (false: W~ is only supervised; the fuser computes the attention of the estimate)
feature_reads_attention: true # FASE/SyncNet: the feature branch reads e = F | W as the attention branch does (false: F alone, as VE's)
lstm_stride: 1          # the LSTM runs on a grid this many times coarser (its squeezed input average-pooled, the decoders' hidden layer upsampled before their last 1x1 conv); 1 = the paper's
