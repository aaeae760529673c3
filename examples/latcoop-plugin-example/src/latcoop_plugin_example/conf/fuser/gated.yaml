name: gated
channels: ${encoder.channels}
