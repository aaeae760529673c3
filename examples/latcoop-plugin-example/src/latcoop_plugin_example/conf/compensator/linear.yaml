name: linear
channels: ${encoder.channels}
gain: 0.5
