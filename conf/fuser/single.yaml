name: single
channels: ${encoder.channels}
