name: mean
channels: ${encoder.channels}
