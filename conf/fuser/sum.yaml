name: sum
channels: ${encoder.channels}
