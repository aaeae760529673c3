name: max
channels: ${encoder.channels}
