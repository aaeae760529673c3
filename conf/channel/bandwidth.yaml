# Latency from the link rate (docs/world.md#the-channel-config-group-channel): per link,
#   latency = processing_ms + 8 * bytes / rate + Exp(jitter_ms), tau = ceil(latency / 0.2 s) frames,
# messages with tau > max_tau dropped. The bytes per message are not set here: they follow from the
# model config (encoder.compression, encoder.precision, the fuser; latcoop.latency.message_size).
name: bandwidth
rate_mbit_s: 10.0     # median link rate (Mbit/s); per link rate_mbit_s * exp(rate_sigma * N(0, 1))
rate_sigma: 0.5       # standard deviation of ln(rate) (dimensionless); 0 = every link at rate_mbit_s
processing_ms: 20.0   # fixed delay per message (ms): encoding, decoding, protocol stack
jitter_ms: 10.0       # mean of the exponential queueing delay (ms); 0 = none
max_tau: ${latency.max_tau}  # frames (latency.frame_s each); a message older than this is dropped
drop: 0.0             # probability that a message is lost whatever its latency
seed: 0
