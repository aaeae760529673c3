# Latency-unaware baseline: the newest received feature, warped to the ego's current frame.
name: none
channels: ${encoder.channels}
history: ${data.history}
